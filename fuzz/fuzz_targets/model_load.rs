//! Any bytes as a model file: a typed error or a model that drives, never a
//! panic. The CRC makes random bytes fail early, so the target also reseals
//! the input (fixes length and CRC) to reach the field decoder.
#![no_main]
use libfuzzer_sys::fuzz_target;
use runtime::{obs::OBS_DIM_MAX, policy::Scratch, Model};

fn try_drive(bytes: &[u8]) {
    let Ok(needed) = export::weights_needed(bytes) else { return };
    // Keep the buffer bounded: real files need under a million f32.
    if needed > 1 << 20 {
        return;
    }
    let mut weights = vec![0.0f32; needed];
    if let Ok(model) = Model::load(bytes, &mut weights) {
        let a = model.act(&[0.1; OBS_DIM_MAX][..model.obs_spec().dim()], &mut Scratch::default());
        assert!((-1.0..=1.0).contains(&a[0]), "actions are clipped");
    }
}

fuzz_target!(|data: &[u8]| {
    try_drive(data);
    if data.len() >= export::PREFIX_LEN {
        let mut sealed = data.to_vec();
        let len = (sealed.len() + export::CRC_LEN) as u32;
        sealed[8..12].copy_from_slice(&len.to_le_bytes());
        let crc = crc32(&sealed);
        sealed.extend_from_slice(&crc.to_le_bytes());
        try_drive(&sealed);
    }
});

/// CRC-32/ISO-HDLC, bitwise (the fuzz target must not depend on export's
/// private constant).
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}
