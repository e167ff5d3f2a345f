"""Agents built alike share their traced JAX functions: a new SBX agent is not traced again.

JAX keys a jitted function's cache on its arguments' tree structure, and a flax ``TrainState``
carries two non-array fields in that structure: ``apply_fn`` (a bound method of the network
module) and ``tx`` (an optax transformation, a pair of closures). Every SBX agent made or
loaded builds new ones, so each new agent missed the cache of every update and policy function
and was traced again: 1.5-2 s of a smoke epoch here, paid at each epoch (a run loads its
checkpoint per epoch), in every evaluation worker and GA rollout that loads a policy.

`share_traces` replaces an agent's static fields by the first equivalent ones this process
saw. Equivalence is by `fingerprint`: functions by their code, defaults, closure contents and
the globals they name; dataclasses (flax modules) by their fields; numbers and strings by
value; anything else only by identity. Two fields with one fingerprint compute the same thing,
so the compiled program a cache hit reuses is the one a new trace would have made: results
are unchanged to the last digit, only the tracing is skipped.
"""

from __future__ import annotations

import dataclasses
import functools
import types
from collections import OrderedDict
from collections.abc import Hashable
from typing import Any

import numpy as np
from flax.training.train_state import TrainState

_SHARED: OrderedDict[Hashable, Any] = OrderedDict()
_LIMIT = 256
"""Static fields kept at most (the least recently used go first): a few per configuration."""


def fingerprint(value: Any) -> Hashable:
    """A hashable key equal for two values only if they compute the same: see the module's
    docstring. A value it cannot look into (or a cycle) counts by identity.

    Args:
        value: a function, method, optax transformation, flax module or plain value.
    """
    return _fingerprint(value, frozenset())


def _fingerprint(value: Any, path: frozenset[int]) -> Hashable:
    if value is None or isinstance(value, (bool, int, str, bytes)):
        return (type(value), value)
    if isinstance(value, (float, complex, np.generic)):
        return (type(value), repr(value))
    if id(value) in path:  # a cycle: what is on the path is compared by identity
        return ("identity", id(value))
    inner = path | {id(value)}
    if isinstance(value, (tuple, list)):
        return (type(value), tuple(_fingerprint(v, inner) for v in value))
    if isinstance(value, dict):
        items = sorted(value.items(), key=lambda item: repr(item[0]))
        return (dict, tuple((repr(k), _fingerprint(v, inner)) for k, v in items))
    if isinstance(value, types.MethodType):
        return ("method", _fingerprint(value.__func__, inner), _fingerprint(value.__self__, inner))
    if isinstance(value, functools.partial):
        parts = (value.func, value.args, value.keywords)
        return ("partial", *(_fingerprint(p, inner) for p in parts))
    if isinstance(value, types.FunctionType):
        return _function(value, inner)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = tuple(
            (f.name, _fingerprint(getattr(value, f.name, None), inner))
            for f in dataclasses.fields(value)
        )
        return ("dataclass", type(value), fields)
    return ("identity", id(value))


def _function(function: types.FunctionType, path: frozenset[int]) -> Hashable:
    """A function by its code (code objects compare by value: a cloudpickled copy of a closure
    equals the original), defaults, closure contents and the globals its code names."""
    code = function.__code__
    cells = tuple(
        _fingerprint(cell.cell_contents, path) if _filled(cell) else ("empty cell",)
        for cell in function.__closure__ or ()
    )
    named = tuple(
        (name, _fingerprint(function.__globals__[name], path))
        for name in code.co_names
        if name in function.__globals__
    )
    defaults = _fingerprint(function.__defaults__, path)
    keyword_defaults = _fingerprint(function.__kwdefaults__, path)
    return ("function", code, defaults, keyword_defaults, cells, named)


def _filled(cell: types.CellType) -> bool:
    try:
        cell.cell_contents  # noqa: B018  (an unfilled cell raises)
    except ValueError:
        return False
    return True


def _shared(value: Any) -> Any:
    """The first value of ``value``'s fingerprint this process saw (``value`` if none)."""
    key = fingerprint(value)
    if key in _SHARED:
        _SHARED.move_to_end(key)
        return _SHARED[key]
    _SHARED[key] = value
    if len(_SHARED) > _LIMIT:
        _SHARED.popitem(last=False)
    return value


def shared_state(state: TrainState) -> TrainState:
    """``state`` with its static (non-array) fields replaced by the first equivalent ones.

    Args:
        state: a flax ``TrainState`` (or a subclass such as SBX's ``RLTrainState``).
    """
    statics = {
        f.name: _shared(getattr(state, f.name))
        for f in dataclasses.fields(state)
        if f.metadata.get("pytree_node", True) is False
    }
    return state.replace(**statics)


def share_traces(model: Any) -> None:
    """Give every ``TrainState`` of an SBX agent (its own and its policy's) shared statics.

    Args:
        model: an SBX algorithm (SAC or TD3) after its model is set up or loaded.
    """
    for owner in (model, getattr(model, "policy", None)):
        if owner is None:
            continue
        for name, value in list(vars(owner).items()):
            if isinstance(value, TrainState):
                setattr(owner, name, shared_state(value))
