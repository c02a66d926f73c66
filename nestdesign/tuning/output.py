"""Output files of a tuning run: ``design.json``, ``tuned.yaml`` and the coefficient files.

``design.json``
    the :class:`~nestdesign.export.design.Design` of the result (schema and fields documented
    in :mod:`nestdesign.export.design`), built by :func:`~nestdesign.export.design.build_design`.
``tuned.yaml``
    the resolved input spec with every tunable replaced by its tuned value; paths are absolute,
    so ``nestdesign analyze OUTDIR/tuned.yaml`` re-runs the analysis from anywhere.
``coefficients.json`` (+ other formats)
    written by :func:`nestdesign.export.write_coefficients` from ``design.json``.

Everything is rendered in memory and written through :func:`nestdesign.atomic.atomic_directory`:
an interrupted run leaves the previous OUTDIR untouched.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from nestdesign._version import __version__
from nestdesign.analysis.params import block_labels
from nestdesign.atomic import atomic_directory, atomic_write_text
from nestdesign.export.coefficients import write_coefficients
from nestdesign.export.design import DESIGN_SCHEMA, Design, build_design
from nestdesign.spec.schema import Spec
from nestdesign.tuning.result import TuningResult

__all__ = ["DESIGN_SCHEMA", "design_document", "tuned_spec_dict", "write_outputs"]

def tuned_spec_dict(spec: Spec, params: Mapping[str, float]) -> dict[str, Any]:
    """The resolved spec as plain data with every tunable parameter replaced by its value."""
    data = spec.to_yaml_dict()
    for lname in spec.loop_names():
        a, _, n = lname.partition(".")
        loop = spec.loop(lname)
        blocks = data["axes"][a][n].get("compensator", [])
        for label, b, bd in zip(block_labels(loop.compensator), loop.compensator, blocks, strict=True):
            for pname in b.params:
                key = f"{lname}.{label}.{pname}"
                if key in params:
                    bd[pname] = float(params[key])
                elif isinstance(bd.get(pname), dict) and "value" in bd[pname]:
                    bd[pname] = float(bd[pname]["value"])
    return data


def design_document(spec: Spec, result: TuningResult) -> Design:
    """The :class:`~nestdesign.export.design.Design` of a tuning result (``design.json``)."""
    return build_design(
        spec, dict(result.params), result.analysis, status=result.status, tuning=result.to_dict(),
        provenance={"seed": result.seed, "starts": result.starts, "backend": result.backend},
    )


def write_outputs(spec: Spec, result: TuningResult, out_dir: str | Path, *,
                  formats: Iterable[str] | None = ("json",)) -> dict[str, Path]:
    """Write ``design.json``, ``tuned.yaml`` and coefficient files into ``out_dir`` atomically.

    Parameters
    ----------
    spec : Spec
        The spec that was tuned.
    result : TuningResult
    out_dir : path
        Replaced as a whole (the previous content is kept if anything fails).
    formats : iterable of str or None
        Coefficient formats for :func:`nestdesign.export.write_coefficients`; ``None`` skips them.
        Only sampled loops (with ``fs_hz``) get coefficients.

    Returns
    -------
    dict
        File name -> final path.
    """

    out_dir = Path(out_dir)
    design = design_document(spec, result)
    names = ["design.json", "tuned.yaml"]
    with atomic_directory(out_dir) as tmp:
        design.save(tmp / "design.json")
        header = (f"# tuned by nestdesign {__version__} from {spec.source_path or spec.name} "
                  f"(sha256 {spec.resolved_sha256}), status {result.status}, seed {result.seed}\n")
        atomic_write_text(tmp / "tuned.yaml", header + yaml.safe_dump(tuned_spec_dict(spec, result.params),
                                                                      sort_keys=False))
        if formats is not None and design.sampled():
            res = write_coefficients(design, tmp, formats=tuple(formats))
            names.extend(Path(p).name for p in _written(res, tmp))
    return {n: out_dir / n for n in names}


def _written(res: Any, tmp: Path) -> list[Path]:
    return [Path(p) for paths in res.files.values() for p in paths]
