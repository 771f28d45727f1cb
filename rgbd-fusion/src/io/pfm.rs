//! Portable float maps (PFM), as Middlebury ships ground-truth disparity.

use std::path::Path;

use crate::error::{Result, RgbdError};

/// A single-channel float image, rows top-down (as images are stored in
/// memory here; PFM files store them bottom-up).
#[derive(Debug, Clone, PartialEq)]
pub struct FloatImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major values, top row first; `inf` as in the file (Middlebury: unknown).
    pub data: Vec<f32>,
}

fn parse_err(name: &str, message: impl Into<String>) -> RgbdError {
    RgbdError::Parse { name: name.to_owned(), line: 0, message: message.into() }
}

/// Decodes a grayscale (`Pf`) PFM; a colour (`PF`) file gives its first channel.
///
/// # Errors
/// [`RgbdError::Parse`] for a bad header or truncated data.
pub fn decode_pfm(bytes: &[u8], name: &str) -> Result<FloatImage> {
    // Three whitespace-separated header tokens after the magic, then one whitespace byte.
    let mut pos = 0;
    let mut token = || -> Result<String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(parse_err(name, "truncated PFM header"));
        }
        Ok(String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let channels = match token()?.as_str() {
        "Pf" => 1,
        "PF" => 3,
        other => return Err(parse_err(name, format!("not a PFM file (magic {other:?})"))),
    };
    let width: u32 = token()?.parse().map_err(|_| parse_err(name, "bad PFM width"))?;
    let height: u32 = token()?.parse().map_err(|_| parse_err(name, "bad PFM height"))?;
    let scale: f32 = token()?.parse().map_err(|_| parse_err(name, "bad PFM scale"))?;
    if scale == 0.0 || !scale.is_finite() || width == 0 || height == 0 {
        return Err(parse_err(name, "PFM scale must be non-zero and the size positive"));
    }
    pos += 1; // the single whitespace byte ending the header
    let n = width as usize * height as usize;
    let need = n * channels * 4;
    let body =
        bytes.get(pos..pos + need).ok_or_else(|| parse_err(name, format!("PFM data truncated: need {need} bytes")))?;
    let little = scale < 0.0;
    let mut data = vec![0f32; n];
    for row in 0..height as usize {
        let dst = (height as usize - 1 - row) * width as usize;
        for x in 0..width as usize {
            let o = ((row * width as usize + x) * channels) * 4;
            let b = [body[o], body[o + 1], body[o + 2], body[o + 3]];
            data[dst + x] = if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) };
        }
    }
    Ok(FloatImage { width, height, data })
}

/// Reads a PFM file.
///
/// # Errors
/// I/O errors and those of [`decode_pfm`].
pub fn read_pfm(path: impl AsRef<Path>) -> Result<FloatImage> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| RgbdError::io(path, e))?;
    decode_pfm(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bottom_up_little_endian_round_trip_and_truncation() {
        let mut f = b"Pf\n2 2\n-1.0\n".to_vec();
        for v in [1.0f32, 2.0, f32::INFINITY, 4.0] {
            f.extend_from_slice(&v.to_le_bytes());
        }
        let img = decode_pfm(&f, "t").unwrap();
        // File rows are bottom-up: the first stored row is the image's last.
        assert_eq!(img.data[..2], [f32::INFINITY, 4.0]);
        assert_eq!(img.data[2..], [1.0, 2.0]);
        assert!(decode_pfm(&f[..f.len() - 1], "t").is_err());
        assert!(decode_pfm(b"P6\n2 2\n255\n", "t").is_err());
    }
}
