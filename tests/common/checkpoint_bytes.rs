//! The byte layout of a checkpoint file (`src/checkpoint.rs`, format version 2), for the tests
//! that edit files as a person with a hex editor would (`tests/checkpoint_file.rs`,
//! `tests/fuzz_checkpoint.rs`).

/// The offsets of the scalar fields, from the start of the file: they follow the program
/// version and the case text with its CRC, whose lengths the file gives.
pub struct Fields {
    /// The scene fingerprint, the first scalar field.
    pub fingerprint: usize,
}

impl Fields {
    pub fn of(bytes: &[u8]) -> Self {
        let len_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        let case_at = 20 + 4 + len_at(20);
        Self {
            fingerprint: case_at + 4 + len_at(case_at) + 4,
        }
    }
    /// The time (after the fingerprint and the checkpoint interval, flag and f64).
    pub fn time(&self) -> usize {
        self.fingerprint + 4 + 9
    }
    /// The count of floating particles anchored (after the time, the step, the last time
    /// step, flag and f64, and the LU fall-back count).
    pub fn anchored(&self) -> usize {
        self.time() + 8 + 8 + 9 + 8
    }
    /// The first byte of the particle columns (after Δx and the two counts).
    pub fn columns(&self) -> usize {
        self.anchored() + 8 + 8 + 8 + 8
    }
}

/// Writes the body length and the checksum of a changed file again (its last four bytes are
/// taken for the old checksum).
pub fn seal(bytes: &mut Vec<u8>) {
    if bytes.len() < 24 {
        return;
    }
    bytes.truncate(bytes.len() - 4);
    let body = (bytes.len() - 20) as u64;
    bytes[12..20].copy_from_slice(&body.to_le_bytes());
    let crc = crc32fast::hash(bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
}
