"""Frequency-flat 2x2 coupling matrices (:class:`CouplingMatrix`) with their YAML files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml
from numpy.typing import NDArray

from nestdesign.atomic import atomic_write_text
from nestdesign.errors import SpecError
from nestdesign.provenance import plain

from nestdesign.plant.model import MATRIX_SCHEMA, SCHEMA_VERSION, _read_yaml

__all__ = ['CouplingMatrix', 'load_coupling_matrix']

@dataclass(frozen=True, eq=False)
class CouplingMatrix:
    """A frequency-flat 2x2 coupling matrix ``y = M x`` with its decomposition.

    Attributes
    ----------
    matrix, sigma : ndarray (2, 2)
        Least-squares estimate (real) and 1-sigma of each element.
    band_hz : (float, float)
        Band the estimate was taken over.
    rotation_deg : float
        Rotation angle of the polar decomposition ``M = R(theta) S`` (S symmetric positive
        definite; a reflection, det M < 0, is folded into ``R`` and flagged by ``reflection``).
    gain : float
        Mean gain sqrt(|det M|).
    gain_mismatch : float
        (s1 - s2) / (s1 + s2) of the singular values.
    reflection : bool
        det M < 0.
    inverse : ndarray (2, 2)
        The decoupling matrix ``M^-1``.
    flatness : ndarray (2, 2)
        Per element, the largest relative departure of the data from the flat estimate in band.
    chi2_dof : float or None
        Against the data's own uncertainties when available.
    provenance : dict
        Sources, settings, version, date.
    covariance : ndarray (4, 4) or None
        Covariance of the elements in row-major order ``(m00, m01, m10, m11)``: ``sigma**2`` on the
        diagonal, and between two elements measured on the same frequency grid (one sweep reading
        both outputs) the correlation of their residuals; None in files written before it was
        stored (the elements are then drawn independently).
    """

    matrix: NDArray[np.float64]
    sigma: NDArray[np.float64]
    band_hz: tuple[float, float]
    rotation_deg: float
    gain: float
    gain_mismatch: float
    reflection: bool
    inverse: NDArray[np.float64]
    flatness: NDArray[np.float64]
    chi2_dof: float | None = None
    provenance: Mapping[str, Any] = field(default_factory=dict)
    name: str = ""
    covariance: NDArray[np.float64] | None = None

    def __str__(self) -> str:
        m, s = self.matrix, self.sigma
        rows = [
            f"  [{m[i, 0]: .6g} +- {s[i, 0]:.2g}, {m[i, 1]: .6g} +- {s[i, 1]:.2g}]" for i in range(2)
        ]
        inv = self.inverse
        return "\n".join(
            [f"CouplingMatrix {self.name}".rstrip(), *rows,
             f"  rotation {self.rotation_deg:.4g} deg{' (with reflection)' if self.reflection else ''}, "
             f"gain {self.gain:.6g}, gain mismatch {self.gain_mismatch:.4g}",
             f"  inverse [[{inv[0, 0]:.6g}, {inv[0, 1]:.6g}], [{inv[1, 0]:.6g}, {inv[1, 1]:.6g}]]",
             f"  band {self.band_hz[0]:.6g} - {self.band_hz[1]:.6g} Hz, max departure from flat "
             f"{np.max(self.flatness):.3g}"
             + (f", chi2/dof {self.chi2_dof:.3g}" if self.chi2_dof is not None else "")]
        )

    def to_dict(self) -> dict[str, Any]:
        """The YAML document as a plain dict."""
        return plain({
            "schema": MATRIX_SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "matrix": self.matrix,
            "sigma": self.sigma,
            "band_hz": list(self.band_hz),
            "rotation_deg": self.rotation_deg,
            "gain": self.gain,
            "gain_mismatch": self.gain_mismatch,
            "reflection": self.reflection,
            "inverse": self.inverse,
            "flatness": self.flatness,
            "chi2_dof": self.chi2_dof,
            **({} if self.covariance is None else {"covariance": self.covariance}),
            "provenance": dict(self.provenance),
        })

    def save(self, path: str | Path) -> Path:
        """Write the YAML file atomically."""
        text = yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None, width=100)
        return atomic_write_text(Path(path), "# nestdesign coupling matrix\n" + text)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "<matrix>") -> "CouplingMatrix":
        """Validate and build from a parsed YAML document."""
        if not isinstance(d, Mapping):
            raise SpecError(f"{where}: expected a mapping at top level")
        keys = set(cls.__dataclass_fields__) | {"schema", "schema_version"}
        bad = set(d) - keys
        if bad:
            raise SpecError(f"{where}: unknown key(s) {sorted(bad)}")
        if d.get("schema") != MATRIX_SCHEMA or d.get("schema_version") != SCHEMA_VERSION:
            raise SpecError(
                f"{where}: schema: expected {MATRIX_SCHEMA!r} version {SCHEMA_VERSION}, got "
                f"{d.get('schema')!r} version {d.get('schema_version')!r}"
            )

        def mat(key: str) -> NDArray:
            try:
                a = np.asarray(d[key], dtype=float)
            except KeyError:
                raise SpecError(f"{where}: {key}: missing") from None
            except (TypeError, ValueError):
                raise SpecError(f"{where}: {key}: expected a 2x2 list of numbers") from None
            if a.shape != (2, 2) or not np.all(np.isfinite(a)):
                raise SpecError(f"{where}: {key}: expected a finite 2x2 matrix, got shape {a.shape}")
            return a

        cov = None
        if d.get("covariance") is not None:
            try:
                cov = np.asarray(d["covariance"], dtype=float)
            except (TypeError, ValueError):
                raise SpecError(f"{where}: covariance: expected a 4x4 list of numbers") from None
            if cov.shape != (4, 4) or not np.all(np.isfinite(cov)):
                raise SpecError(f"{where}: covariance: expected a finite 4x4 matrix (elements m00 m01 m10 m11), "
                                f"got shape {cov.shape}")
            if not np.allclose(cov, cov.T, rtol=1e-9, atol=0.0):
                raise SpecError(f"{where}: covariance: expected a symmetric matrix")
        try:
            return cls(
                covariance=cov,
                matrix=mat("matrix"),
                sigma=mat("sigma"),
                band_hz=(float(d["band_hz"][0]), float(d["band_hz"][1])),
                rotation_deg=float(d["rotation_deg"]),
                gain=float(d["gain"]),
                gain_mismatch=float(d["gain_mismatch"]),
                reflection=bool(d["reflection"]),
                inverse=mat("inverse"),
                flatness=mat("flatness"),
                chi2_dof=None if d.get("chi2_dof") is None else float(d["chi2_dof"]),
                provenance=d.get("provenance") or {},
                name=str(d.get("name") or ""),
            )
        except KeyError as exc:
            raise SpecError(f"{where}: {exc.args[0]}: missing") from None


def load_coupling_matrix(path: str | Path) -> CouplingMatrix:
    """Read a ``nestdesign-matrix`` YAML file (raises :class:`SpecError` naming file and key).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    CouplingMatrix
    """
    return CouplingMatrix.from_dict(_read_yaml(path), where=str(path))
