"""Compact binary rows: a Frame or a sample as MessagePack that comes back exactly.

The recording's row encoding (schema version 2; version 1 rows are `codec` JSON). Plain values
(float, int, str, bool, None, bytes, list, str-keyed dict) are MessagePack's own; the rest are
extension values:

    DATACLASS  [class id, field values in the class's field order]
    F64        a numpy float64's 8 bytes          NDARRAY  [dtype str, shape, raw bytes]
    NPSCALAR   [dtype str, raw bytes]             TUPLE    [items]
    ENUM       [class id, value]                  JSON     `codec.dumps` text (anything else)

A class id indexes the writer's class table — (module:Class, field names) in order of first
use — which the recording stores beside the rows (`RowEncoder.new_classes`), so a row is built
back by field name even after the class gained or lost fields. Only dataclasses and enums of
this project's packages are built back (`codec._cls`), as with the JSON codec.

Speed: a frozen dataclass met again (the same object as in the previous row, e.g. guidance
recomputed once a second) is not encoded again. About 6× faster and 4× smaller than the JSON
rows (benchmarks/bench_recording.py prints the figures).
"""

from __future__ import annotations

import dataclasses
import enum
import operator
from collections.abc import Callable
from typing import Any

import msgpack
import numpy as np

from server.recording.codec import _cls, dumps, loads

DATACLASS, F64, NDARRAY, NPSCALAR, TUPLE, ENUM, JSON = 1, 2, 3, 4, 5, 6, 7
ClassEntry = tuple[str, list[str] | None]  # ("module:Class", field names; None for an enum)


class RowEncoder:
    """Encodes rows; keeps the class table and, for one row, the last row's frozen records."""

    def __init__(self) -> None:
        self.table: list[ClassEntry] = []
        self._classes: dict[type, tuple[int, Callable[[Any], tuple], bool]] = {}
        self._enums: dict[type, int] = {}
        self._packers: list[msgpack.Packer] = []
        self._depth = 0
        self._memo: dict[int, tuple[Any, msgpack.ExtType]] = {}
        self._memo_next: dict[int, tuple[Any, msgpack.ExtType]] = {}
        self._reported = 0

    def encode(self, obj: Any) -> bytes:
        """One row's bytes."""
        out = self._pack(obj)
        self._memo, self._memo_next = self._memo_next, {}
        return out

    def new_classes(self) -> list[tuple[int, ClassEntry]]:
        """Class-table entries added since the last call: (id, entry) to store with the rows."""
        start, self._reported = self._reported, len(self.table)
        return list(enumerate(self.table[start:], start))

    # ------------------------------------------------------------------ internals
    def _pack(self, obj: Any) -> bytes:
        d = self._depth  # a Packer is not re-entrant: one per nesting depth
        if d == len(self._packers):
            self._packers.append(
                msgpack.Packer(default=self._default, strict_types=True, use_bin_type=True)
            )
        self._depth = d + 1
        try:
            return self._packers[d].pack(obj)
        finally:
            self._depth = d

    def _class(self, t: type) -> tuple[int, Callable[[Any], tuple], bool]:
        got = self._classes.get(t)
        if got is None:
            names = [f.name for f in dataclasses.fields(t)]
            getter = operator.attrgetter(*names) if len(names) > 1 else _one(names)
            got = (len(self.table), getter, t.__dataclass_params__.frozen)
            self._classes[t] = got
            self.table.append((f"{t.__module__}:{t.__qualname__}", names))
        return got

    def _default(self, o: Any) -> msgpack.ExtType:
        t = type(o)
        if t is np.float64:
            return msgpack.ExtType(F64, o.tobytes())
        if t is tuple:
            return msgpack.ExtType(TUPLE, self._pack(list(o)))
        if t is np.ndarray and o.dtype.kind in "biuf":
            return msgpack.ExtType(NDARRAY, self._pack([o.dtype.str, list(o.shape), o.tobytes()]))
        if t in self._classes or dataclasses.is_dataclass(t):
            return self._dataclass(o, t)
        if isinstance(o, np.generic) and o.dtype.kind in "biuf":
            return msgpack.ExtType(NPSCALAR, self._pack([o.dtype.str, o.tobytes()]))
        if isinstance(o, enum.Enum):
            if t not in self._enums:
                self._enums[t] = len(self.table)
                self.table.append((f"{t.__module__}:{t.__qualname__}", None))
            return msgpack.ExtType(ENUM, self._pack([self._enums[t], o.value]))
        return msgpack.ExtType(JSON, dumps(o).encode())

    def _dataclass(self, o: Any, t: type) -> msgpack.ExtType:
        cid, getter, frozen = self._class(t)
        if frozen:
            hit = self._memo.get(id(o))
            if hit is not None and hit[0] is o:
                self._memo_next[id(o)] = hit
                return hit[1]
        ext = msgpack.ExtType(DATACLASS, self._pack([cid, *getter(o)]))
        if frozen:
            self._memo_next[id(o)] = (o, ext)
        return ext


class RowDecoder:
    """Builds rows back with a recording's class table; `load()` gives the table (read again
    when a row names a class it has not seen: a recording still being written)."""

    def __init__(self, load: Callable[[], dict[int, ClassEntry]]) -> None:
        self._load = load
        self._entries: dict[int, ClassEntry] = load()
        self._built: dict[int, tuple[type, list[str] | None, set[str], set[str]]] = {}

    def decode(self, data: bytes) -> Any:
        return msgpack.unpackb(data, ext_hook=self._hook, raw=False, strict_map_key=False)

    def _class(self, cid: int) -> tuple[type, list[str] | None, set[str], set[str]]:
        """(class, recorded field names, its __init__ fields, all its fields)."""
        got = self._built.get(cid)
        if got is None:
            if cid not in self._entries:
                self._entries = self._load()
            if cid not in self._entries:
                raise ValueError(f"row refers to class {cid}, not in the recording's class table")
            ref, names = self._entries[cid]
            cls = _cls(ref)
            if names is None:
                if not (isinstance(cls, type) and issubclass(cls, enum.Enum)):
                    raise ValueError(f"{ref} is not an enum")
                got = (cls, None, set(), set())
            else:
                if not dataclasses.is_dataclass(cls):
                    raise ValueError(f"{ref} is not a dataclass")
                fields = dataclasses.fields(cls)
                got = (cls, names, {f.name for f in fields if f.init}, {f.name for f in fields})
            self._built[cid] = got
        return got

    def _hook(self, code: int, data: bytes) -> Any:
        if code == F64:
            return np.frombuffer(data, "<f8")[0] if len(data) == 8 else _bad(code)
        if code == DATACLASS:
            cid, *values = self.decode(data)
            cls, names, init, known = self._class(cid)
            kw = dict(zip(names, values, strict=True))
            obj = cls(**{k: v for k, v in kw.items() if k in init})
            for k, v in kw.items():  # fields outside __init__ (a field the class lost: dropped)
                if k in known and k not in init:
                    object.__setattr__(obj, k, v)
            return obj
        if code == TUPLE:
            return tuple(self.decode(data))
        if code == NDARRAY:
            dtype, shape, raw = self.decode(data)
            return np.frombuffer(raw, _numeric(dtype)).reshape(shape).copy()
        if code == NPSCALAR:
            dtype, raw = self.decode(data)
            return np.frombuffer(raw, _numeric(dtype))[0]
        if code == ENUM:
            cid, value = self.decode(data)
            cls, names, _, _ = self._class(cid)
            if names is not None:
                raise ValueError(f"class {cid} is not an enum")
            return cls(value)
        if code == JSON:
            return loads(data.decode())
        return _bad(code)


def _numeric(dtype: str) -> np.dtype:
    dt = np.dtype(dtype)
    if dt.kind not in "biuf":
        raise ValueError(f"row holds an array of {dtype}, not numbers")
    return dt


def _bad(code: int) -> Any:
    raise ValueError(f"row holds an unknown or malformed value (extension {code})")


def _one(names: list[str]) -> Callable[[Any], tuple]:
    get = operator.attrgetter(names[0]) if names else None
    return (lambda o: (get(o),)) if get else (lambda o: ())
