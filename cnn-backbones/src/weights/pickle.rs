//! A small pickle virtual machine for PyTorch state dicts.
//!
//! It understands the opcodes `torch.save` emits (protocols 2–4) and builds a
//! [`Value`] tree. Globals are never executed: the three callables a state dict
//! needs (`collections.OrderedDict`, `torch._utils._rebuild_tensor_v2` and the
//! typed storage classes) are recognised by name, anything else stays an
//! opaque [`Value::Call`]. Every read is bounds-checked, so a truncated or
//! corrupted stream is a [`WeightsError`], never a panic.

use std::collections::HashMap;

use crate::error::WeightsError;

/// A decoded pickle value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `None`.
    None,
    /// A boolean.
    Bool(bool),
    /// An integer that fits in 64 bits.
    Int(i64),
    /// A float.
    Float(f64),
    /// A text string.
    Str(String),
    /// A byte string.
    Bytes(Vec<u8>),
    /// A tuple.
    Tuple(Vec<Value>),
    /// A list.
    List(Vec<Value>),
    /// A dict (or `OrderedDict`), in insertion order.
    Dict(Vec<(Value, Value)>),
    /// A global reference `module.name`.
    Global(String, String),
    /// A persistent id (PyTorch storages).
    PersistentId(Box<Value>),
    /// A tensor rebuilt by `torch._utils._rebuild_tensor_v2`.
    Tensor(TensorRef),
    /// Any other callable applied to arguments; kept, never executed.
    Call(Box<Value>, Box<Value>),
}

/// A tensor as the pickle describes it: a view into a storage.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorRef {
    /// The storage key (the persistent id's third element).
    pub storage_key: String,
    /// The storage element type, e.g. `FloatStorage`.
    pub storage_type: String,
    /// Offset of element 0 in the storage, in elements.
    pub offset: usize,
    /// Shape.
    pub shape: Vec<usize>,
    /// Strides, in elements.
    pub strides: Vec<usize>,
}

/// Upper bound on a single length field (1 GiB), so hostile lengths fail early.
const MAX_LEN: usize = 1 << 30;

#[derive(Debug)]
enum Item {
    Value(Value),
    Mark,
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], WeightsError> {
        if n > MAX_LEN || self.data.len() - self.pos < n {
            return Err(WeightsError::Truncated { what: "pickle stream", offset: self.pos });
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, WeightsError> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, WeightsError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Result<u32, WeightsError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn line(&mut self) -> Result<String, WeightsError> {
        let rest = &self.data[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or(WeightsError::Truncated { what: "pickle line", offset: self.pos })?;
        let s = String::from_utf8_lossy(&rest[..end]).into_owned();
        self.pos += end + 1;
        Ok(s)
    }
}

fn corrupt(offset: usize, msg: impl Into<String>) -> WeightsError {
    WeightsError::Corrupt { offset, message: msg.into() }
}

fn long_from_le(bytes: &[u8], offset: usize) -> Result<i64, WeightsError> {
    if bytes.is_empty() {
        return Ok(0);
    }
    if bytes.len() > 8 {
        return Err(corrupt(offset, "integer wider than 64 bits"));
    }
    let mut buf = if bytes[bytes.len() - 1] & 0x80 != 0 { [0xffu8; 8] } else { [0u8; 8] };
    buf[..bytes.len()].copy_from_slice(bytes);
    Ok(i64::from_le_bytes(buf))
}

/// Parses one pickle starting at `*pos` in `data`; on success `*pos` is just
/// past its `STOP` opcode.
pub fn parse(data: &[u8], pos: &mut usize) -> Result<Value, WeightsError> {
    let mut r = Reader { data, pos: *pos };
    let mut stack: Vec<Item> = Vec::new();
    let mut memo: HashMap<u32, Value> = HashMap::new();
    loop {
        let at = r.pos;
        let op = r.u8()?;
        if let Some(v) = literal(op, &mut r, at)? {
            stack.push(Item::Value(v));
            continue;
        }
        match op {
            0x80 => {
                r.u8()?; // PROTO
            }
            0x95 => {
                r.take(8)?; // FRAME
            }
            b'.' => {
                // STOP
                let v = pop_value(&mut stack, at)?;
                *pos = r.pos;
                return Ok(v);
            }
            b'(' => stack.push(Item::Mark),
            b't' => {
                let items = pop_to_mark(&mut stack, at)?;
                stack.push(Item::Value(Value::Tuple(items)))
            }
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                if stack.len() < n {
                    return Err(corrupt(at, "tuple opcode on a short stack"));
                }
                let mut items = Vec::with_capacity(n);
                for it in stack.drain(stack.len() - n..) {
                    match it {
                        Item::Value(v) => items.push(v),
                        Item::Mark => return Err(corrupt(at, "mark inside a tuple")),
                    }
                }
                stack.push(Item::Value(Value::Tuple(items)))
            }
            b'l' => {
                let items = pop_to_mark(&mut stack, at)?;
                stack.push(Item::Value(Value::List(items)))
            }
            b'a' => {
                let v = pop_value(&mut stack, at)?;
                match stack.last_mut() {
                    Some(Item::Value(Value::List(l))) => l.push(v),
                    _ => return Err(corrupt(at, "APPEND to a non-list")),
                }
            }
            b'e' => {
                let items = pop_to_mark(&mut stack, at)?;
                match stack.last_mut() {
                    Some(Item::Value(Value::List(l))) => l.extend(items),
                    _ => return Err(corrupt(at, "APPENDS to a non-list")),
                }
            }
            b'd' => {
                let items = pop_to_mark(&mut stack, at)?;
                let dict = pairs(items, at)?;
                stack.push(Item::Value(Value::Dict(dict)))
            }
            b's' => {
                let v = pop_value(&mut stack, at)?;
                let k = pop_value(&mut stack, at)?;
                dict_insert(&mut stack, vec![(k, v)], at)?;
            }
            b'u' => {
                let items = pop_to_mark(&mut stack, at)?;
                let kv = pairs(items, at)?;
                dict_insert(&mut stack, kv, at)?;
            }
            b'c' => {
                let module = r.line()?;
                let name = r.line()?;
                stack.push(Item::Value(Value::Global(module, name)))
            }
            0x93 => {
                let name = pop_value(&mut stack, at)?;
                let module = pop_value(&mut stack, at)?;
                match (module, name) {
                    (Value::Str(m), Value::Str(n)) => stack.push(Item::Value(Value::Global(m, n))),
                    _ => return Err(corrupt(at, "STACK_GLOBAL needs two strings")),
                }
            }
            b'R' => {
                let args = pop_value(&mut stack, at)?;
                let func = pop_value(&mut stack, at)?;
                stack.push(Item::Value(reduce(func, args, at)?))
            }
            0x81 => {
                // NEWOBJ: cls.__new__(cls, *args)
                let args = pop_value(&mut stack, at)?;
                let cls = pop_value(&mut stack, at)?;
                stack.push(Item::Value(reduce(cls, args, at)?))
            }
            b'b' => {
                // BUILD: object state (e.g. an OrderedDict's `_metadata`); ignored.
                pop_value(&mut stack, at)?;
                if !matches!(stack.last(), Some(Item::Value(_))) {
                    return Err(corrupt(at, "BUILD without an object"));
                }
            }
            b'Q' => {
                let pid = pop_value(&mut stack, at)?;
                stack.push(Item::Value(Value::PersistentId(Box::new(pid))))
            }
            b'q' | b'r' | 0x94 => {
                let idx = match op {
                    b'q' => r.u8()? as u32,
                    b'r' => r.u32()?,
                    _ => memo.len() as u32,
                };
                match stack.last() {
                    Some(Item::Value(v)) => {
                        memo.insert(idx, v.clone());
                    }
                    _ => return Err(corrupt(at, "memo put on an empty stack")),
                }
            }
            b'h' | b'j' => {
                let idx = if op == b'h' { r.u8()? as u32 } else { r.u32()? };
                let v = memo.get(&idx).ok_or_else(|| corrupt(at, format!("memo get of unknown slot {idx}")))?;
                stack.push(Item::Value(v.clone()))
            }
            b'0' => {
                stack.pop().ok_or_else(|| corrupt(at, "POP on an empty stack"))?;
            }
            b'2' => {
                let v = pop_value(&mut stack, at)?;
                stack.push(Item::Value(v.clone()));
                stack.push(Item::Value(v));
            }
            other => return Err(corrupt(at, format!("unsupported pickle opcode 0x{other:02x}"))),
        }
    }
}

/// The value a literal opcode pushes (a constant, a number, a string or
/// an empty container), reading its operand; `None` for any other opcode.
fn literal(op: u8, r: &mut Reader<'_>, at: usize) -> Result<Option<Value>, WeightsError> {
    match op {
        b'N' => Ok(Some(Value::None)),
        0x88 => Ok(Some(Value::Bool(true))),
        0x89 => Ok(Some(Value::Bool(false))),
        b'K' => {
            let v = r.u8()?;
            Ok(Some(Value::Int(v as i64)))
        }
        b'M' => {
            let v = r.u16()?;
            Ok(Some(Value::Int(v as i64)))
        }
        b'J' => {
            let v = r.u32()? as i32;
            Ok(Some(Value::Int(v as i64)))
        }
        0x8a => {
            let n = r.u8()? as usize;
            let v = long_from_le(r.take(n)?, at)?;
            Ok(Some(Value::Int(v)))
        }
        0x8b => {
            let n = r.u32()? as usize;
            let v = long_from_le(r.take(n)?, at)?;
            Ok(Some(Value::Int(v)))
        }
        b'G' => {
            let b = r.take(8)?;
            let v = f64::from_be_bytes(b.try_into().map_err(|_| corrupt(at, "float"))?);
            Ok(Some(Value::Float(v)))
        }
        b'X' | 0x8c | 0x8d => {
            let n = match op {
                b'X' => r.u32()? as usize,
                0x8c => r.u8()? as usize,
                _ => {
                    let b = r.take(8)?;
                    usize::try_from(u64::from_le_bytes(b.try_into().map_err(|_| corrupt(at, "len"))?))
                        .map_err(|_| corrupt(at, "length overflow"))?
                }
            };
            let s = std::str::from_utf8(r.take(n)?).map_err(|_| corrupt(at, "string is not UTF-8"))?;
            Ok(Some(Value::Str(s.to_owned())))
        }
        b'T' | b'U' | b'B' | b'C' => {
            let n = if matches!(op, b'T' | b'B') { r.u32()? as usize } else { r.u8()? as usize };
            let b = r.take(n)?.to_vec();
            let v = if matches!(op, b'T' | b'U') {
                Value::Str(String::from_utf8_lossy(&b).into_owned())
            } else {
                Value::Bytes(b)
            };
            Ok(Some(v))
        }
        b')' => Ok(Some(Value::Tuple(Vec::new()))),
        b']' => Ok(Some(Value::List(Vec::new()))),
        b'}' => Ok(Some(Value::Dict(Vec::new()))),
        _ => Ok(None),
    }
}

fn pop_value(stack: &mut Vec<Item>, at: usize) -> Result<Value, WeightsError> {
    match stack.pop() {
        Some(Item::Value(v)) => Ok(v),
        Some(Item::Mark) => Err(corrupt(at, "unexpected mark")),
        None => Err(corrupt(at, "pop from an empty stack")),
    }
}

fn pop_to_mark(stack: &mut Vec<Item>, at: usize) -> Result<Vec<Value>, WeightsError> {
    let mark =
        stack.iter().rposition(|i| matches!(i, Item::Mark)).ok_or_else(|| corrupt(at, "no mark on the stack"))?;
    let items = stack
        .drain(mark + 1..)
        .map(|i| match i {
            Item::Value(v) => v,
            Item::Mark => Value::None,
        })
        .collect();
    stack.pop();
    Ok(items)
}

fn pairs(items: Vec<Value>, at: usize) -> Result<Vec<(Value, Value)>, WeightsError> {
    if !items.len().is_multiple_of(2) {
        return Err(corrupt(at, "odd number of dict items"));
    }
    let mut out = Vec::with_capacity(items.len() / 2);
    let mut it = items.into_iter();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        out.push((k, v));
    }
    Ok(out)
}

fn dict_insert(stack: &mut [Item], kv: Vec<(Value, Value)>, at: usize) -> Result<(), WeightsError> {
    match stack.last_mut() {
        Some(Item::Value(Value::Dict(d))) => {
            d.extend(kv);
            Ok(())
        }
        _ => Err(corrupt(at, "SETITEM(S) on a non-dict")),
    }
}

fn as_usize(v: &Value, at: usize, what: &str) -> Result<usize, WeightsError> {
    match v {
        Value::Int(i) if *i >= 0 => Ok(*i as usize),
        _ => Err(corrupt(at, format!("{what} must be a non-negative integer"))),
    }
}

fn usize_tuple(v: &Value, at: usize, what: &str) -> Result<Vec<usize>, WeightsError> {
    match v {
        Value::Tuple(items) | Value::List(items) => items.iter().map(|i| as_usize(i, at, what)).collect(),
        _ => Err(corrupt(at, format!("{what} must be a tuple"))),
    }
}

fn reduce(func: Value, args: Value, at: usize) -> Result<Value, WeightsError> {
    let Value::Global(module, name) = &func else {
        return Ok(Value::Call(Box::new(func), Box::new(args)));
    };
    match (module.as_str(), name.as_str()) {
        ("collections", "OrderedDict") => Ok(Value::Dict(Vec::new())),
        ("torch._utils", "_rebuild_tensor_v2") | ("torch._utils", "_rebuild_tensor") => {
            let Value::Tuple(a) = &args else {
                return Err(corrupt(at, "_rebuild_tensor_v2 arguments must be a tuple"));
            };
            if a.len() < 4 {
                return Err(corrupt(at, "_rebuild_tensor_v2 needs (storage, offset, size, stride)"));
            }
            let Value::PersistentId(pid) = &a[0] else {
                return Err(corrupt(at, "tensor storage is not a persistent id"));
            };
            let Value::Tuple(p) = pid.as_ref() else {
                return Err(corrupt(at, "storage persistent id must be a tuple"));
            };
            // ('storage', torch.FloatStorage, key, location, numel[, view_metadata])
            let (storage_type, storage_key) = match (p.get(1), p.get(2)) {
                (Some(Value::Global(_, t)), Some(Value::Str(k))) => (t.clone(), k.clone()),
                _ => return Err(corrupt(at, "storage persistent id is not ('storage', type, key, ...)")),
            };
            let shape = usize_tuple(&a[2], at, "tensor size")?;
            let strides = usize_tuple(&a[3], at, "tensor stride")?;
            if shape.len() != strides.len() {
                return Err(corrupt(at, "tensor size and stride differ in rank"));
            }
            Ok(Value::Tensor(TensorRef {
                storage_key,
                storage_type,
                offset: as_usize(&a[1], at, "storage offset")?,
                shape,
                strides,
            }))
        }
        _ => Ok(Value::Call(Box::new(func), Box::new(args))),
    }
}
