//! A minimal zip writer (PKWARE APPNOTE 6.3: local headers, central directory, end record;
//! deflate, no zip64, so each entry and the archive stay below 4 GiB), enough for an FMU
//! (FMI 2.0.4 §2.3 / FMI 3.0 §2.5: a zip archive with deflate or stored entries).
//! Timestamps are fixed (1980-01-01) so the same inputs give the same archive.

use flate2::Compression;
use flate2::write::DeflateEncoder;
use std::io::{self, Write};

/// Writes the archive of `entries` (path inside the zip, contents) to `out`.
pub fn write(out: &mut impl Write, entries: &[(String, Vec<u8>)]) -> io::Result<()> {
    let too_big =
        |what: &str| io::Error::other(format!("{what} exceeds the 4 GiB of a zip without zip64"));
    let mut central = Vec::new();
    let mut offset: u64 = 0;
    for (name, data) in entries {
        let mut enc = DeflateEncoder::new(Vec::new(), Compression::default());
        enc.write_all(data)?;
        let packed = enc.finish()?;
        let crc = crc32fast::hash(data);
        let (size, csize) = (
            u32::try_from(data.len()).map_err(|_| too_big(name))?,
            u32::try_from(packed.len()).map_err(|_| too_big(name))?,
        );
        let name_len =
            u16::try_from(name.len()).map_err(|_| io::Error::other("entry name too long"))?;
        // common part of the local and central headers: version needed 2.0, flags 0 (bit 11
        // would mark UTF-8 names; ours are ASCII), deflate, DOS time 00:00, date 1980-01-01
        let mut common = Vec::new();
        common.extend_from_slice(&20u16.to_le_bytes());
        common.extend_from_slice(&0u16.to_le_bytes());
        common.extend_from_slice(&8u16.to_le_bytes());
        common.extend_from_slice(&0u16.to_le_bytes());
        common.extend_from_slice(&0x0021u16.to_le_bytes());
        common.extend_from_slice(&crc.to_le_bytes());
        common.extend_from_slice(&csize.to_le_bytes());
        common.extend_from_slice(&size.to_le_bytes());
        common.extend_from_slice(&name_len.to_le_bytes());
        common.extend_from_slice(&0u16.to_le_bytes()); // extra field length
        let mut local = Vec::new();
        local.extend_from_slice(&0x04034b50u32.to_le_bytes());
        local.extend_from_slice(&common);
        local.extend_from_slice(name.as_bytes());
        out.write_all(&local)?;
        out.write_all(&packed)?;
        central.extend_from_slice(&0x02014b50u32.to_le_bytes());
        central.extend_from_slice(&(0x0300u16 | 20).to_le_bytes()); // made by: Unix, 2.0
        central.extend_from_slice(&common);
        central.extend_from_slice(&0u16.to_le_bytes()); // comment length
        central.extend_from_slice(&0u16.to_le_bytes()); // disk number
        central.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
        central.extend_from_slice(&(0o100644u32 << 16).to_le_bytes()); // external: -rw-r--r--
        let at = u32::try_from(offset).map_err(|_| too_big("the archive"))?;
        central.extend_from_slice(&at.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
        offset += (local.len() + packed.len()) as u64;
    }
    let count = u16::try_from(entries.len()).map_err(|_| io::Error::other("too many entries"))?;
    let cd_at = u32::try_from(offset).map_err(|_| too_big("the archive"))?;
    out.write_all(&central)?;
    let mut end = Vec::new();
    end.extend_from_slice(&0x06054b50u32.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    end.extend_from_slice(&count.to_le_bytes());
    end.extend_from_slice(&count.to_le_bytes());
    end.extend_from_slice(&(central.len() as u32).to_le_bytes());
    end.extend_from_slice(&cd_at.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    out.write_all(&end)
}
