"""Validates FMUs with FMPy and lists what they declare.

usage: fmu_validate.py FMU...  → JSON on stdout: for each FMU its FMI version, the problems
validate_fmu reports, the zip entries and the variables (name, causality, unit).
"""

import json
import sys
import zipfile

from fmpy import read_model_description
from fmpy.validation import validate_fmu

report = []
for path in sys.argv[1:]:
    md = read_model_description(path)
    report.append(
        {
            "fmu": path,
            "fmi_version": md.fmiVersion,
            "problems": [str(p) for p in validate_fmu(path)],
            "entries": zipfile.ZipFile(path).namelist(),
            "can_get_and_set_state": bool(md.coSimulation.canGetAndSetFMUstate),
            "variables": [
                {"name": v.name, "causality": v.causality, "unit": v.unit}
                for v in md.modelVariables
            ],
        }
    )
print(json.dumps(report))
