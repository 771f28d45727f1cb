#!/usr/bin/env python3
"""Writes a small VGG-16 checkpoint in PyTorch's zip format with torchvision
key names, using only Python's standard library (no torch needed).

    python3 gen_vgg_pth.py OUT.pth

Widths are reduced (4, 8, 8, 16, 16; fc 32; fc8 10 classes) so the file is
small. Every tensor element is value(k, i) = ((7 i + 13 k) % 17 - 8) / 64,
k the tensor's index in KEYS order and i its row-major element index: exact
in float32, so the Rust test can recompute it. `features.0.weight` is stored
non-contiguously (column-major strides) to exercise stride handling.
"""
import collections
import pickle
import struct
import sys
import types
import zipfile

WIDTHS = [4, 8, 8, 16, 16]
BLOCK_CONVS = [2, 2, 3, 3, 3]
FC = 32
CLASSES = 10


def keys():
    out, idx, c_in = [], 0, 3
    for block, n in enumerate(BLOCK_CONVS):
        c_out = WIDTHS[block]
        for _ in range(n):
            out.append((f"features.{idx}.weight", (c_out, c_in, 3, 3)))
            out.append((f"features.{idx}.bias", (c_out,)))
            c_in = c_out
            idx += 2
        idx += 1
    last = WIDTHS[4] * 49
    out += [("classifier.0.weight", (FC, last)), ("classifier.0.bias", (FC,)),
            ("classifier.3.weight", (FC, FC)), ("classifier.3.bias", (FC,)),
            ("classifier.6.weight", (CLASSES, FC)), ("classifier.6.bias", (CLASSES,))]
    return out


def value(k, i):
    return ((7 * i + 13 * k) % 17 - 8) / 64.0


# Stand-ins for the torch globals the pickle names (never executed on load).
torch = types.ModuleType("torch")
torch_utils = types.ModuleType("torch._utils")


class FloatStorage:
    pass


def _rebuild_tensor_v2(*args):
    raise RuntimeError("stand-in only")


FloatStorage.__module__ = "torch"
FloatStorage.__qualname__ = "FloatStorage"
_rebuild_tensor_v2.__module__ = "torch._utils"
torch.FloatStorage = FloatStorage
torch_utils._rebuild_tensor_v2 = _rebuild_tensor_v2
sys.modules["torch"] = torch
sys.modules["torch._utils"] = torch_utils


class StorageRef:
    def __init__(self, key, numel):
        self.key, self.numel = key, numel


class TensorRef:
    def __init__(self, key, shape, strides, numel):
        self.storage = StorageRef(key, numel)
        self.shape, self.strides = tuple(shape), tuple(strides)

    def __reduce__(self):
        return (_rebuild_tensor_v2,
                (self.storage, 0, self.shape, self.strides, False, collections.OrderedDict()))


class Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        if isinstance(obj, StorageRef):
            return ("storage", FloatStorage, obj.key, "cpu", obj.numel)
        return None


def row_major_strides(shape):
    strides, acc = [], 1
    for d in reversed(shape):
        strides.insert(0, acc)
        acc *= d
    return strides


def main(out):
    state = collections.OrderedDict()
    storages = []
    for k, (name, shape) in enumerate(keys()):
        numel = 1
        for d in shape:
            numel *= d
        column_major = name == "features.0.weight"
        if column_major:
            strides, acc = [], 1
            for d in shape:
                strides.append(acc)
                acc *= d
        else:
            strides = row_major_strides(shape)
        data = [0.0] * numel
        rm = row_major_strides(shape)
        for i in range(numel):
            # Logical index of row-major element i, stored at sum(idx * stride).
            rem, off = i, 0
            for d, s in zip(rm, strides):
                q, rem = divmod(rem, d)
                off += q * s
            data[off] = value(k, i)
        key = str(k)
        state[name] = TensorRef(key, shape, strides, numel)
        storages.append((key, struct.pack(f"<{numel}f", *data)))
    import io
    buf = io.BytesIO()
    Pickler(buf, protocol=2).dump(state)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        z.writestr("archive/data.pkl", buf.getvalue())
        z.writestr("archive/byteorder", "little")
        for key, raw in storages:
            z.writestr(f"archive/data/{key}", raw)
        z.writestr("archive/version", "3\n")


if __name__ == "__main__":
    main(sys.argv[1])
