"""Naming of compensator parameters: block labels, dotted keys (``h.dws.gain.k``), tunables with bounds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

from nestdesign.errors import SpecError
from nestdesign.spec.compensators import REGISTRY
from nestdesign.spec.schema import CompBlock, Spec, Tunable

__all__ = ["TunableParam", "block_labels", "loop_key", "param_key", "param_value", "tunable_parameters"]


def block_labels(blocks: Iterable[CompBlock]) -> list[str]:
    """Labels of a compensator's blocks: the ``name``, else the type (numbered ``lowpass1``,
    ``lowpass2`` when a type repeats), as used in parameter keys.

    Parameters
    ----------
    blocks : iterable of CompBlock
        The compensator blocks in order.

    Returns
    -------
    list of str
    """
    blocks = list(blocks)
    counts: dict[str, int] = {}
    for b in blocks:
        counts[b.type] = counts.get(b.type, 0) + 1
    seen: dict[str, int] = {}
    labels = []
    for b in blocks:
        if b.name:
            labels.append(b.name)
        elif counts[b.type] == 1:
            labels.append(b.type)
        else:
            seen[b.type] = seen.get(b.type, 0) + 1
            labels.append(f"{b.type}{seen[b.type]}")
    return labels


def loop_key(loop: str) -> str:
    """Spec key path of a dotted loop name: ``h.dws`` -> ``axes.h.dws`` (for error messages).

    Parameters
    ----------
    loop : str
        Dotted loop name ``axis.loop``.

    Returns
    -------
    str
    """
    axis, _, name = loop.partition(".")
    return f"axes.{axis}.{name}"


def param_key(loop: str, block_label: str, param: str) -> str:
    """Dotted name of a compensator parameter, e.g. ``h.dws.gain.k``.

    Parameters
    ----------
    loop : str
        Dotted loop name (``h.dws``).
    block_label : str
        The block's label (:func:`block_labels`).
    param : str
        Parameter name.

    Returns
    -------
    str
    """
    return f"{loop}.{block_label}.{param}"


@dataclass(frozen=True)
class TunableParam:
    """A tunable compensator parameter with its bounds (physical units, Hz for frequencies)."""

    key: str
    loop: str
    block: str
    param: str
    kind: str
    value: float
    lower: float
    upper: float


def tunable_parameters(spec: Spec) -> list[TunableParam]:
    """Every tunable parameter of every loop, with bounds (registry defaults where not given).

    Parameters
    ----------
    spec : Spec
        The spec.

    Returns
    -------
    list of TunableParam

    Raises
    ------
    SpecError
        A log-scaled parameter with a bound <= 0.
    """
    out = []
    for lname in spec.loop_names():
        loop = spec.loop(lname)
        for label, b in zip(block_labels(loop.compensator), loop.compensator, strict=True):
            bt = REGISTRY[b.type]
            for pname, v in b.params.items():
                if isinstance(v, Tunable) and v.tune:
                    ps = bt.param(pname)
                    lo_d, hi_d = ps.default_bounds(v.value)
                    lo = v.min if v.min is not None else lo_d
                    hi = v.max if v.max is not None else hi_d
                    if lo <= 0 and ps.kind in ("gain", "frequency", "q", "ratio"):
                        raise SpecError(
                            f"{spec.source_path or 'spec'}: axes.{lname.replace('.', '.')}: {label}.{pname}: "
                            f"tuning bounds must be > 0 for log scaling, found min {lo}"
                        )
                    out.append(
                        TunableParam(param_key(lname, label, pname), lname, label, pname, ps.kind, v.value, lo, hi)
                    )
    return out


def param_value(v: Any) -> Any:
    """A parameter's value: the start value of a :class:`Tunable`, else ``v``.

    Parameters
    ----------
    v : Tunable or any
        A block parameter as the spec holds it.

    Returns
    -------
    any
    """
    return v.value if isinstance(v, Tunable) else v
