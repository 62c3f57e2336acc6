#!/usr/bin/env bash
# Peers side by side (issue 8): sets up everything it needs from a clean clone and runs
# isph-r, PySPH and SPlisHSPlasH on the common case, then writes benches/results/peers.md.
#
#   bash benches/peers/run.sh [bench.py options, e.g. --dx 0.04 --threads 1,2]
#
# Two virtual environments (gitignored): benches/peers/.venv with pysph==1.0b2 (built from
# source, about 6 minutes on 2 free cores) and benches/peers/.venv-sps with
# pysplishsplash==2.19.0 and numpy<2 (a binary wheel; kept apart so that neither's numpy pin
# can break the other). Runs at low priority (nice 10): the machine is shared.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
py="${PYTHON:-python3}"

if [ ! -x "$here/.venv/bin/pysph" ]; then
    "$py" -m venv "$here/.venv"
    "$here/.venv/bin/pip" install --upgrade pip wheel setuptools
    # matplotlib: dam_break_2d.py's post-processing imports it, and fails the run without it
    "$here/.venv/bin/pip" install "numpy<2" cython mako matplotlib
    nice -n 10 "$here/.venv/bin/pip" install "pysph==1.0b2"
fi
if ! LD_PRELOAD=/lib/x86_64-linux-gnu/libGLdispatch.so.0 "$here/.venv-sps/bin/python" \
        -c "import pysplishsplash" 2>/dev/null; then
    "$py" -m venv "$here/.venv-sps"
    "$here/.venv-sps/bin/pip" install "pysplishsplash==2.19.0" "numpy<2"
fi
# the table's plot needs matplotlib; bench.py itself is standard-library Python
"$here/.venv-sps/bin/python" -c "import matplotlib" 2>/dev/null \
    || "$here/.venv-sps/bin/pip" install matplotlib
(cd "$root" && cargo build --release --bin isph-r)
cd "$root"
nice -n 10 "$here/.venv-sps/bin/python" "$here/bench.py" "$@"
