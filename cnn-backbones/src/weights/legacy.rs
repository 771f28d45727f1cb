//! PyTorch's legacy (non-zip, PyTorch ≤ 1.5) `.pth` format.
//!
//! Layout: four pickles (the magic number `0x1950a86a20f9469cfc6c`, the
//! protocol version 1001, system info, and the saved object whose tensors are
//! `_rebuild_tensor_v2` calls on persistent storage ids), a pickled list of
//! storage keys, then per key an `i64` element count and the raw little-endian
//! elements. Tensors are views (offset, shape, strides) into those storages;
//! [`read_legacy`] gathers every view into a dense row-major [`HostTensor`],
//! so non-contiguous layouts (e.g. TF-converted weights stored
//! `[kh][kw][ci][co]`) come out right.

use std::collections::HashMap;

use super::pickle::{self, TensorRef, Value};
use super::{HostTensor, StateDict, bytes_to_f32};
use crate::error::WeightsError;

/// The magic number pickle as `torch.save` writes it with protocol 2:
/// `LONG1` with 10 bytes.
const MAGIC: [u8; 12] = [0x8a, 0x0a, 0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19];
const PROTOCOL_VERSION: i64 = 1001;

/// True if `head` starts with the legacy magic-number pickle.
pub fn has_magic(head: &[u8]) -> bool {
    head.len() >= 15 && head[0] == 0x80 && head[2..14] == MAGIC && head[14] == b'.'
}

/// Element type name and byte size of a typed storage class.
fn storage_dtype(storage_type: &str) -> Option<(&'static str, usize)> {
    Some(match storage_type {
        "FloatStorage" => ("F32", 4),
        "DoubleStorage" => ("F64", 8),
        "HalfStorage" => ("F16", 2),
        "BFloat16Storage" => ("BF16", 2),
        "LongStorage" => ("I64", 8),
        "IntStorage" => ("I32", 4),
        "ShortStorage" => ("I16", 2),
        "CharStorage" => ("I8", 1),
        "ByteStorage" => ("U8", 1),
        "BoolStorage" => ("BOOL", 1),
        _ => return None,
    })
}

fn corrupt(offset: usize, message: impl Into<String>) -> WeightsError {
    WeightsError::Corrupt { offset, message: message.into() }
}

/// Reads a legacy `.pth` file's bytes into a state dict. A checkpoint whose
/// root is `{"state_dict": {...}}` (or `"model"`) is unwrapped.
///
/// # Errors
/// Truncated or corrupt streams, unsupported storage types, tensor views that
/// reach outside their storage, a wrong protocol version or a big-endian file.
pub fn read_legacy(bytes: &[u8]) -> Result<StateDict, WeightsError> {
    if !has_magic(bytes) {
        return Err(WeightsError::UnknownFormat("no legacy PyTorch magic number".into()));
    }
    let mut pos = 15;
    match pickle::parse(bytes, &mut pos)? {
        Value::Int(PROTOCOL_VERSION) => {}
        other => return Err(corrupt(pos, format!("protocol version {other:?}, expected {PROTOCOL_VERSION}"))),
    }
    let sys_info = pickle::parse(bytes, &mut pos)?;
    if let Value::Dict(items) = &sys_info {
        let little = items.iter().find(|(k, _)| *k == Value::Str("little_endian".into()));
        if matches!(little, Some((_, Value::Bool(false)))) {
            return Err(corrupt(pos, "big-endian legacy files are not supported"));
        }
    }
    let root = pickle::parse(bytes, &mut pos)?;
    let keys = match pickle::parse(bytes, &mut pos)? {
        Value::List(k) => k,
        other => return Err(corrupt(pos, format!("storage key list expected, got {other:?}"))),
    };
    // Storages follow in key-list order: i64 element count, then the data.
    // Every element size must be known before the first is read: an unknown
    // type or a key the list lacks would misalign every storage after it.
    let element_sizes = element_sizes(&root)?;
    if let Some(missing) =
        element_sizes.keys().find(|k| !keys.iter().any(|key| matches!(key, Value::Str(s) if s == *k)))
    {
        return Err(corrupt(
            pos,
            format!("a tensor refers to storage {missing:?}, which the file's storage list lacks"),
        ));
    }
    let mut storages: HashMap<String, (usize, &[u8])> = HashMap::new();
    for key in keys {
        let Value::Str(key) = key else { return Err(corrupt(pos, "storage key is not a string")) };
        let count_bytes =
            bytes.get(pos..pos + 8).ok_or(WeightsError::Truncated { what: "storage size", offset: pos })?;
        let count = i64::from_le_bytes(count_bytes.try_into().map_err(|_| corrupt(pos, "storage size"))?);
        let count = usize::try_from(count).map_err(|_| corrupt(pos, format!("negative storage size {count}")))?;
        pos += 8;
        // Unused storages (no tensor names their type) are skipped as bytes.
        let esize = element_sizes.get(&key).copied().unwrap_or(1);
        let len = count.checked_mul(esize).ok_or_else(|| corrupt(pos, "storage size overflow"))?;
        if bytes.len() - pos < len {
            return Err(WeightsError::Truncated { what: "storage data", offset: pos });
        }
        storages.insert(key, (count, &bytes[pos..pos + len]));
        pos += len;
    }
    let entries = match unwrap_root(root) {
        Value::Dict(items) => items,
        other => return Err(corrupt(0, format!("the saved object is not a state dict ({})", short(&other)))),
    };
    let mut out = StateDict::new();
    for (k, v) in entries {
        let Value::Str(name) = k else { continue };
        let Value::Tensor(t) = v else { continue };
        let tensor = gather(&name, &t, &storages)?;
        out.insert(name, tensor);
    }
    Ok(out)
}

fn short(v: &Value) -> String {
    let s = format!("{v:?}");
    s.chars().take(60).collect()
}

/// Element size of every storage a tensor of `root` uses, by storage key.
///
/// # Errors
/// [`WeightsError::UnsupportedDType`] for a storage type this reader does
/// not know (its element size, and so every later storage's position, would
/// be unknown).
fn element_sizes(root: &Value) -> Result<HashMap<String, usize>, WeightsError> {
    fn walk(v: &Value, out: &mut HashMap<String, usize>) -> Result<(), WeightsError> {
        match v {
            Value::Tensor(t) => {
                let (_, size) = storage_dtype(&t.storage_type).ok_or_else(|| WeightsError::UnsupportedDType {
                    name: format!("storage {}", t.storage_key),
                    dtype: t.storage_type.clone(),
                })?;
                out.entry(t.storage_key.clone()).or_insert(size);
                Ok(())
            }
            Value::Dict(items) => items.iter().try_for_each(|(_, v)| walk(v, out)),
            Value::List(items) | Value::Tuple(items) => items.iter().try_for_each(|v| walk(v, out)),
            _ => Ok(()),
        }
    }
    let mut out = HashMap::new();
    walk(root, &mut out)?;
    Ok(out)
}

fn unwrap_root(root: Value) -> Value {
    if let Value::Dict(items) = &root {
        let is_tensor_dict = items.iter().any(|(_, v)| matches!(v, Value::Tensor(_)));
        if !is_tensor_dict {
            for wanted in ["state_dict", "model_state_dict", "model"] {
                if let Some((_, v)) = items.iter().find(|(k, _)| *k == Value::Str(wanted.into())) {
                    return v.clone();
                }
            }
        }
    }
    root
}

fn gather(name: &str, t: &TensorRef, storages: &HashMap<String, (usize, &[u8])>) -> Result<HostTensor, WeightsError> {
    let (dtype, esize) = storage_dtype(&t.storage_type)
        .ok_or_else(|| WeightsError::UnsupportedDType { name: name.to_owned(), dtype: t.storage_type.clone() })?;
    let &(len, data) = storages
        .get(&t.storage_key)
        .ok_or_else(|| corrupt(0, format!("tensor {name}: storage {} is not in the file", t.storage_key)))?;
    let out_of_bounds = || WeightsError::ViewOutOfBounds {
        name: name.to_owned(),
        offset: t.offset,
        shape: t.shape.clone(),
        strides: t.strides.clone(),
        storage_len: len,
    };
    let numel: usize = t.shape.iter().product();
    if numel > 0 {
        let last =
            t.shape.iter().zip(&t.strides).try_fold(t.offset, |acc, (&n, &s)| acc.checked_add((n - 1).checked_mul(s)?));
        match last {
            Some(last) if last < len => {}
            _ => return Err(out_of_bounds()),
        }
    }
    let values = bytes_to_f32(&data[..len * esize], dtype, name)?;
    let mut out = Vec::with_capacity(numel);
    let rank = t.shape.len();
    let mut idx = vec![0usize; rank];
    for _ in 0..numel {
        let off: usize = t.offset + idx.iter().zip(&t.strides).map(|(i, s)| i * s).sum::<usize>();
        out.push(values[off]);
        for d in (0..rank).rev() {
            idx[d] += 1;
            if idx[d] < t.shape[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    HostTensor::new(t.shape.clone(), out)
}

/// One tensor for [`write_legacy`]: a strided `f32` view into its own storage.
#[derive(Debug, Clone)]
pub struct LegacyTensor {
    /// Shape.
    pub shape: Vec<usize>,
    /// Strides in elements (any layout, e.g. column-major).
    pub strides: Vec<usize>,
    /// Offset of element 0 in `storage`.
    pub offset: usize,
    /// The storage.
    pub storage: Vec<f32>,
}

/// Writes a state dict in the legacy format, as `torch.save` with
/// `_use_new_zipfile_serialization=False` would, one `FloatStorage` per
/// tensor. Meant for test fixtures; the storages' layouts are kept as given.
pub fn write_legacy(tensors: &[(&str, LegacyTensor)]) -> Vec<u8> {
    let mut b = Vec::new();
    let text = |b: &mut Vec<u8>, s: &str| {
        b.push(b'X');
        b.extend_from_slice(&(s.len() as u32).to_le_bytes());
        b.extend_from_slice(s.as_bytes());
    };
    let int = |b: &mut Vec<u8>, v: usize| {
        b.push(b'J');
        b.extend_from_slice(&(v as i32).to_le_bytes());
    };
    // Magic number, protocol version, system info.
    b.extend_from_slice(&[0x80, 0x02]);
    b.extend_from_slice(&MAGIC);
    b.push(b'.');
    b.extend_from_slice(&[0x80, 0x02, b'M', 0xe9, 0x03, b'.']);
    b.extend_from_slice(&[0x80, 0x02, b'}', b'(']);
    text(&mut b, "protocol_version");
    int(&mut b, PROTOCOL_VERSION as usize);
    text(&mut b, "little_endian");
    b.push(0x88);
    text(&mut b, "type_sizes");
    b.extend_from_slice(b"}(");
    for (k, v) in [("short", 2), ("int", 4), ("long", 4)] {
        text(&mut b, k);
        int(&mut b, v);
    }
    b.extend_from_slice(b"uu.");
    // The state dict.
    b.extend_from_slice(&[0x80, 0x02]);
    b.extend_from_slice(b"ccollections\nOrderedDict\n)R(");
    for (i, (name, t)) in tensors.iter().enumerate() {
        text(&mut b, name);
        b.extend_from_slice(b"ctorch._utils\n_rebuild_tensor_v2\n((");
        text(&mut b, "storage");
        b.extend_from_slice(b"ctorch\nFloatStorage\n");
        text(&mut b, &i.to_string());
        text(&mut b, "cpu");
        int(&mut b, t.storage.len());
        b.extend_from_slice(b"NtQ");
        int(&mut b, t.offset);
        for dims in [&t.shape, &t.strides] {
            b.push(b'(');
            for &d in dims.iter() {
                int(&mut b, d);
            }
            b.push(b't');
        }
        b.push(0x89);
        b.extend_from_slice(b"ccollections\nOrderedDict\n)RtR");
    }
    b.extend_from_slice(b"u.");
    // Storage keys, then the storages.
    b.extend_from_slice(&[0x80, 0x02, b']', b'(']);
    for i in 0..tensors.len() {
        text(&mut b, &i.to_string());
    }
    b.extend_from_slice(b"e.");
    for (_, t) in tensors {
        b.extend_from_slice(&(t.storage.len() as i64).to_le_bytes());
        for v in &t.storage {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}
