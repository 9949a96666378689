"""Records as JSON that comes back exactly: dataclasses, numpy arrays and scalars, enums, NaN.

`dumps(obj)` writes a dataclass (a Frame, a Measurement, a guidance record, …) as JSON with small
tags — `{"__dc__": "module:Class", …fields}`, `{"__nd__": [...], "dtype": "float64"}`,
`{"__np__": "float64", "v": 1.5}`, `{"__enum__": "module:Class", "v": …}`, a pydantic model
(a Scenario) as `{"__pyd__": "module:Class", "v": its JSON dump}` — and floats written
with Python's repr (NaN and ±Infinity as JSON5-style literals), so `loads(dumps(x))` equals `x`
value for value and type for type. Only dataclasses and enums of this project's packages are
built back (a recording from elsewhere cannot make `loads` construct anything else).
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import json
from typing import Any

import numpy as np
from pydantic import BaseModel

ALLOWED_PACKAGES = ("sim_core", "server")


_PLAIN = (float, int, str, bool, type(None))


def _enc(o: Any) -> Any:
    t = type(o)
    if t in _PLAIN:
        return o
    if t is list:
        return [_enc(v) for v in o]
    if hasattr(t, "__dataclass_fields__"):
        d = {"__dc__": f"{t.__module__}:{t.__qualname__}"}
        for name in t.__dataclass_fields__:
            if t.__dataclass_fields__[name]._field_type is dataclasses._FIELD:
                d[name] = _enc(getattr(o, name))
        return d
    if t is np.ndarray:
        return {"__nd__": o.tolist(), "dtype": str(o.dtype), "shape": list(o.shape)}
    if isinstance(o, np.generic):
        return {"__np__": t.__name__, "v": o.item()}
    if isinstance(o, BaseModel):
        return {"__pyd__": f"{t.__module__}:{t.__qualname__}", "v": o.model_dump(mode="json")}
    if isinstance(o, enum.Enum):
        return {"__enum__": f"{t.__module__}:{t.__qualname__}", "v": _enc(o.value)}
    if isinstance(o, dict):
        if all(type(k) is str for k in o):
            return {k: _enc(v) for k, v in o.items()}
        return {"__map__": [[_enc(k), _enc(v)] for k, v in o.items()]}
    if isinstance(o, tuple):
        return {"__tuple__": [_enc(v) for v in o]}
    if isinstance(o, (bool, int, float, str)):  # subclasses (e.g. a str enum handled above)
        return o
    raise TypeError(f"cannot record a {t.__name__}")


def _cls(ref: str) -> type:
    mod, _, name = ref.partition(":")
    if mod.split(".")[0] not in ALLOWED_PACKAGES:
        raise ValueError(f"recording refers to {ref}, outside this project")
    obj: Any = importlib.import_module(mod)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def _dec(o: Any) -> Any:
    if isinstance(o, list):
        return [_dec(v) for v in o]
    if not isinstance(o, dict):
        return o
    if "__dc__" in o:
        cls = _cls(o["__dc__"])
        if not dataclasses.is_dataclass(cls):
            raise ValueError(f"{o['__dc__']} is not a dataclass")
        kw = {k: _dec(v) for k, v in o.items() if k != "__dc__"}
        init = {f.name for f in dataclasses.fields(cls) if f.init}
        obj = cls(**{k: v for k, v in kw.items() if k in init})
        for k, v in kw.items():  # fields outside __init__
            if k not in init:
                object.__setattr__(obj, k, v)
        return obj
    if "__pyd__" in o:
        cls = _cls(o["__pyd__"])
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)):
            raise ValueError(f"{o['__pyd__']} is not a model")
        return cls.model_validate(o["v"])
    if "__nd__" in o:
        return np.array(o["__nd__"], dtype=o["dtype"]).reshape(o["shape"])
    if "__np__" in o:
        return getattr(np, o["__np__"])(o["v"])
    if "__enum__" in o:
        cls = _cls(o["__enum__"])
        if not issubclass(cls, enum.Enum):
            raise ValueError(f"{o['__enum__']} is not an enum")
        return cls(_dec(o["v"]))
    if "__tuple__" in o:
        return tuple(_dec(v) for v in o["__tuple__"])
    if "__map__" in o:
        return {_dec(k): _dec(v) for k, v in o["__map__"]}
    return {k: _dec(v) for k, v in o.items()}


def dumps(obj: Any) -> str:
    """A record → JSON text (exact; see the module docstring)."""
    return json.dumps(_enc(obj), allow_nan=True, separators=(",", ":"))


def loads(text: str) -> Any:
    """JSON text from `dumps` → the record."""
    return _dec(json.loads(text))
