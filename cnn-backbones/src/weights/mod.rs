//! Weight files: PyTorch `.pth` (zip and legacy), safetensors, into a
//! [`StateDict`] of dense row-major `f32` host tensors.
//!
//! [`load_state_dict`] detects the format from the file's first bytes:
//! - legacy PyTorch (≤ 1.5, non-zip): read by this crate's own pickle reader
//!   ([`legacy`]), which honours non-contiguous strides;
//! - zip PyTorch (≥ 1.6, torchvision's downloads): read with `pytorch-reader`;
//! - safetensors: read with `safetensors`;
//! - burn's own burnpack records for caching a (fine-tuned) network: [`record`].
//!
//! Networks take a [`StateDict`] and check it against their parameter list
//! ([`StateDict::take`] and [`StateDict::finish`]), so a wrong file is a
//! [`WeightsError::Mismatch`] listing every missing, unexpected and
//! mis-shaped key.

pub mod legacy;
pub mod pickle;
pub mod record;

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{KeyMismatch, WeightsError};

/// A dense row-major tensor on the host.
#[derive(Debug, Clone, PartialEq)]
pub struct HostTensor {
    /// Shape (empty for a scalar).
    pub shape: Vec<usize>,
    /// Row-major values.
    pub data: Vec<f32>,
}

impl HostTensor {
    /// A tensor from a shape and row-major values.
    ///
    /// # Errors
    /// [`WeightsError::Corrupt`] if `data.len()` is not the product of `shape`.
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Result<Self, WeightsError> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            return Err(WeightsError::Corrupt {
                offset: 0,
                message: format!("shape {shape:?} needs {n} values, got {}", data.len()),
            });
        }
        Ok(Self { shape, data })
    }
}

/// Named tensors, as a PyTorch `state_dict()`.
#[derive(Debug, Clone, Default)]
pub struct StateDict {
    tensors: BTreeMap<String, HostTensor>,
    mismatch: KeyMismatch,
}

impl StateDict {
    /// An empty state dict.
    pub fn new() -> Self {
        Self::default()
    }

    /// Inserts (or replaces) a tensor.
    pub fn insert(&mut self, name: impl Into<String>, tensor: HostTensor) {
        self.tensors.insert(name.into(), tensor);
    }

    /// The tensor named `name`, if present.
    pub fn get(&self, name: &str) -> Option<&HostTensor> {
        self.tensors.get(name)
    }

    /// Tensor names in sorted order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.tensors.keys().map(String::as_str)
    }

    /// Number of tensors.
    pub fn len(&self) -> usize {
        self.tensors.len()
    }

    /// True when there are no tensors.
    pub fn is_empty(&self) -> bool {
        self.tensors.is_empty()
    }

    /// Removes and returns the tensor `name` if it has shape `shape`; records
    /// it as missing or mis-shaped otherwise (see [`StateDict::finish`]) and
    /// returns `None`.
    pub fn take(&mut self, name: &str, shape: &[usize]) -> Option<HostTensor> {
        match self.tensors.remove(name) {
            None => {
                self.mismatch.missing.push(name.to_owned());
                None
            }
            Some(t) if t.shape != shape => {
                self.mismatch.mis_shaped.push((name.to_owned(), shape.to_vec(), t.shape));
                None
            }
            Some(t) => Some(t),
        }
    }

    /// Drops every remaining key for which `ignore` is true (e.g. BatchNorm's
    /// `num_batches_tracked`).
    pub fn ignore(&mut self, ignore: impl Fn(&str) -> bool) {
        self.tensors.retain(|k, _| !ignore(k));
    }

    /// Ends a load: every key still present is unexpected. Returns the full
    /// mismatch report as an error if anything was missing, mis-shaped or left.
    pub fn finish(mut self) -> Result<(), WeightsError> {
        self.mismatch.unexpected = self.tensors.keys().cloned().collect();
        if self.mismatch.is_empty() { Ok(()) } else { Err(WeightsError::Mismatch(self.mismatch)) }
    }
}

/// The container formats [`load_state_dict`] recognises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightFormat {
    /// PyTorch ≤ 1.5 sequential pickles.
    PytorchLegacy,
    /// PyTorch ≥ 1.6 zip archive.
    PytorchZip,
    /// Hugging Face safetensors.
    Safetensors,
}

/// Detects the weight format from the first bytes of a file.
///
/// # Errors
/// [`WeightsError::UnknownFormat`] for anything else.
pub fn detect_format(head: &[u8]) -> Result<WeightFormat, WeightsError> {
    if head.starts_with(b"PK\x03\x04") {
        return Ok(WeightFormat::PytorchZip);
    }
    if legacy::has_magic(head) {
        return Ok(WeightFormat::PytorchLegacy);
    }
    if head.len() >= 9 && head[8] == b'{' {
        return Ok(WeightFormat::Safetensors);
    }
    Err(WeightsError::UnknownFormat(format!("first bytes {:02x?}", &head[..head.len().min(8)])))
}

/// Reads a weight file in any supported format.
///
/// # Errors
/// [`WeightsError::Io`] when the file cannot be read; an unknown format,
/// corrupt or truncated content, or a NaN or infinite value as
/// [`WeightsError::InFile`] naming the file ([`WeightsError::cause`] gives
/// the error inside).
pub fn load_state_dict(path: impl AsRef<Path>) -> Result<StateDict, WeightsError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| WeightsError::Io { path: path.to_owned(), source })?;
    let in_file = |e: WeightsError| WeightsError::InFile { path: path.to_owned(), source: Box::new(e) };
    let dict = match detect_format(&bytes).map_err(in_file)? {
        WeightFormat::PytorchLegacy => legacy::read_legacy(&bytes),
        WeightFormat::Safetensors => read_safetensors(&bytes),
        WeightFormat::PytorchZip => read_pytorch_zip(path),
    }
    .map_err(in_file)?;
    // A NaN or infinite weight would make every output NaN (and a comparison
    // with reference logits vacuous): refused here, naming the tensor.
    if let Some(name) = dict.tensors.iter().find(|(_, t)| t.data.iter().any(|v| !v.is_finite())).map(|(n, _)| n) {
        return Err(in_file(WeightsError::Corrupt {
            offset: 0,
            message: format!("tensor {name} holds NaN or infinite values"),
        }));
    }
    Ok(dict)
}

fn reader_error(format: &'static str, e: impl std::fmt::Display) -> WeightsError {
    WeightsError::Reader { format, message: e.to_string() }
}

/// Reads a zip-format PyTorch checkpoint (torchvision's `.pth`) with
/// `pytorch-reader`. A checkpoint holding `{"state_dict": ...}` is unwrapped.
///
/// # Errors
/// [`WeightsError::Reader`] for anything the reader rejects.
pub fn read_pytorch_zip(path: &Path) -> Result<StateDict, WeightsError> {
    let reader = pytorch_reader::PytorchReader::new(path).map_err(|e| reader_error("pytorch zip", e))?;
    let mut out = StateDict::new();
    for (name, t) in reader.tensors() {
        let bytes = t.read().map_err(|e| reader_error("pytorch zip", e))?;
        let data = bytes_to_f32(&bytes, dtype_name(t.dtype()), name)?;
        out.insert(name.clone(), HostTensor::new(t.shape().to_vec(), data)?);
    }
    Ok(out)
}

fn dtype_name(d: pytorch_reader::DType) -> &'static str {
    use pytorch_reader::DType as D;
    match d {
        D::F64 => "F64",
        D::F32 => "F32",
        D::F16 => "F16",
        D::BF16 => "BF16",
        D::I64 => "I64",
        D::I32 => "I32",
        D::I16 => "I16",
        D::I8 => "I8",
        D::U64 => "U64",
        D::U32 => "U32",
        D::U16 => "U16",
        D::U8 => "U8",
        D::Bool => "BOOL",
    }
}

/// Reads a safetensors file's bytes.
///
/// # Errors
/// [`WeightsError::Reader`] for a malformed header, unsupported dtypes.
pub fn read_safetensors(bytes: &[u8]) -> Result<StateDict, WeightsError> {
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| reader_error("safetensors", e))?;
    let mut out = StateDict::new();
    for (name, view) in st.tensors() {
        let dtype = format!("{:?}", view.dtype());
        let data = bytes_to_f32(view.data(), &dtype, &name)?;
        out.insert(name, HostTensor::new(view.shape().to_vec(), data)?);
    }
    Ok(out)
}

/// Converts little-endian element bytes of the named dtype (`F32`, `F64`,
/// `F16`, `BF16`, `I64`, `I32`, `I16`, `I8`, `U8`, `BOOL`, …) to `f32`.
pub(crate) fn bytes_to_f32(bytes: &[u8], dtype: &str, name: &str) -> Result<Vec<f32>, WeightsError> {
    let chunks = |n: usize| -> Result<std::slice::ChunksExact<'_, u8>, WeightsError> {
        if !bytes.len().is_multiple_of(n) {
            return Err(WeightsError::Corrupt {
                offset: 0,
                message: format!("tensor {name}: {} bytes is not a multiple of {n}", bytes.len()),
            });
        }
        Ok(bytes.chunks_exact(n))
    };
    let v = match dtype {
        "F32" => chunks(4)?.map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect(),
        "F64" => chunks(8)?.map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32).collect(),
        "F16" => chunks(2)?.map(|c| f16_to_f32(u16::from_le_bytes([c[0], c[1]]))).collect(),
        "BF16" => chunks(2)?.map(|c| f32::from_bits((u16::from_le_bytes([c[0], c[1]]) as u32) << 16)).collect(),
        "I64" => chunks(8)?.map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32).collect(),
        "U64" => chunks(8)?.map(|c| u64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32).collect(),
        "I32" => chunks(4)?.map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f32).collect(),
        "U32" => chunks(4)?.map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f32).collect(),
        "I16" => chunks(2)?.map(|c| i16::from_le_bytes([c[0], c[1]]) as f32).collect(),
        "U16" => chunks(2)?.map(|c| u16::from_le_bytes([c[0], c[1]]) as f32).collect(),
        "I8" => bytes.iter().map(|&b| b as i8 as f32).collect(),
        "U8" | "BOOL" => bytes.iter().map(|&b| b as f32).collect(),
        other => return Err(WeightsError::UnsupportedDType { name: name.to_owned(), dtype: other.to_owned() }),
    };
    Ok(v)
}

/// IEEE half to single precision.
fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = match (exp, frac) {
        (0, 0) => sign,
        (0, f) => {
            // Subnormal: renormalise.
            let mut e = 127 - 15 + 1;
            let mut f = f;
            while f & 0x400 == 0 {
                f <<= 1;
                e -= 1;
            }
            sign | ((e as u32) << 23) | ((f & 0x3ff) << 13)
        }
        (0x1f, f) => sign | 0x7f80_0000 | (f << 13),
        (e, f) => sign | ((e + 127 - 15) << 23) | (f << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_precision_known_values() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 5.960_464_5e-8);
        assert!(f16_to_f32(0x7c00).is_infinite());
    }

    #[test]
    fn take_reports_every_problem() {
        let mut sd = StateDict::new();
        sd.insert("a", HostTensor::new(vec![2], vec![1.0, 2.0]).unwrap());
        sd.insert("b", HostTensor::new(vec![3], vec![0.0; 3]).unwrap());
        sd.insert("extra", HostTensor::new(vec![], vec![0.0]).unwrap());
        assert!(sd.take("a", &[2]).is_some());
        assert!(sd.take("b", &[4]).is_none());
        assert!(sd.take("c", &[1]).is_none());
        let Err(WeightsError::Mismatch(m)) = sd.finish() else { panic!("expected a mismatch") };
        assert_eq!(m.missing, vec!["c"]);
        assert_eq!(m.unexpected, vec!["extra"]);
        assert_eq!(m.mis_shaped, vec![("b".to_owned(), vec![4], vec![3])]);
    }
}
