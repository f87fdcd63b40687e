//! Helpers shared by the integration tests.
#![allow(dead_code)]

/// CRC-32 (IEEE 802.3, reflected, as PNG chunks use it).
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG file whose header says `w × h` texels of `bit_depth` bits and `colour_type`, followed
/// by an empty image stream: enough for a header check, while a decoder would need every texel.
pub fn png_header_only(w: u32, h: u32, bit_depth: u8, colour_type: u8) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut v = (data.len() as u32).to_be_bytes().to_vec();
        let body: Vec<u8> = kind.iter().chain(data).copied().collect();
        v.extend(&body);
        v.extend(crc32(&body).to_be_bytes());
        v
    };
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    // Deflate, adaptive filter, no interlace.
    ihdr.extend([bit_depth, colour_type, 0, 0, 0]);
    let mut png = vec![0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(chunk(b"IEND", &[]));
    png
}

/// A fuzzer's time budget: `CATOPTRIC_FUZZ_SECS` seconds (default 10).
pub fn fuzz_budget() -> std::time::Duration {
    let s = std::env::var("CATOPTRIC_FUZZ_SECS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10.0);
    std::time::Duration::from_secs_f64(s)
}

/// Every shipped scene file (`scenes/*.toml` and `scenes/hard/*.toml`), sorted.
pub fn shipped_scene_files() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<_> = ["", "hard"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// Says on the test command's own output that `test` checked nothing, and why: written to the
/// process's standard error stream itself (`/dev/stderr`), past the test harness's capture of
/// `eprintln!`, which hides the output of passing tests — so that "N passed" is not read as N
/// checks made.
pub fn skipped(test: &str, why: &str) {
    use std::io::Write;
    let line = format!("SKIPPED {test}: {why}\n");
    // One write, so that tests on other threads do not interleave their lines.
    match std::fs::OpenOptions::new().append(true).open("/dev/stderr") {
        Ok(mut f) => {
            let _ = f.write_all(line.as_bytes());
        }
        Err(_) => eprint!("{line}"),
    }
}
