"""From the chosen candidate to a :class:`~nestdesign.plant.PlantModel`: covariance, root
uncertainties, the verdict, flags for degenerate roots, statistics and provenance."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import FitError, FitQualityWarning
from nestdesign.fit.nls import NlsResult, log_residual
from nestdesign.fit.order import Candidate
from nestdesign.fit.problem import Problem
from nestdesign.fit.repair import degenerate_positions
from nestdesign.fit.verdict import judge, true_runs
from nestdesign.fit.weights import Weights
from nestdesign.lti.zpk import root_to_hz_q, zpk_response
from nestdesign.plant import FitCovariance, FitStats, PlantModel
from nestdesign.provenance import provenance_record

__all__ = ["Built", "announce", "build_model", "root_flags", "gap_flags", "best_per_order",
           "GAP_TOL"]

#: Largest |log(H / H_path)| (6 dB or 40 deg) of the model between two neighbouring points
#: from the straight log-log path between its values at them before it is named.
GAP_TOL = float(np.log(2.0))

def best_per_order(cands: list[Candidate]) -> list[Candidate]:
    """One candidate per (nz, np): the lowest chi2, in the order first tried."""
    best: dict[tuple[int, int], Candidate] = {}
    for c in cands:
        key = (c.nz, c.np_)
        if key not in best or c.chi2 < best[key].chi2:
            best[key] = c
    return list(best.values())


def root_flags(zeros: NDArray, poles: NDArray, band_hz, q_max: float,
               n_fixed: tuple[int, int] = (0, 0)) -> list[str]:
    """Name degenerate roots that survived :func:`~nestdesign.fit.repair.repair`: duplicates,
    Q at the cap, roots far outside the band, and right-half-plane poles (roots in rad/s;
    fixed roots, listed last, are skipped)."""
    out: list[str] = []
    f_lo, f_hi = band_hz
    x_band = (2 * np.pi * f_lo, 2 * np.pi * f_hi)
    text = {"duplicate": "duplicate {}", "Q cap": f"{{}} at the Q cap {q_max:.3g}",
            "outside": f"{{}} far outside the band {f_lo:.4g}-{f_hi:.4g} Hz"}
    for label, given, nfix, cap in (("zero", zeros, n_fixed[0], None),
                                    ("pole", poles, n_fixed[1], q_max)):
        roots = np.asarray(given, dtype=complex)
        up = roots[: roots.size - nfix]
        up = up[up.imag >= 0]
        bad = degenerate_positions(up, x_band, cap)
        for i, r in enumerate(up):
            f, q = root_to_hz_q(r)
            name = f"{label} at {f:.4g} Hz" + (f" (Q {q:.3g})" if r.imag > 0 else "")
            out += [text[why].format(name) for j, why in bad if j == i]
            if label == "pole" and r.real > 0:
                out.append(f"right-half-plane {name}")
    return out


def gap_flags(zeros: NDArray, poles: NDArray, k: float, delay_s: float,
              f_hz: NDArray, n: int = 17) -> list[str]:
    """Bands between neighbouring points where the model leaves the straight path (log |H| and
    phase linear in log f) between its own values at the points by more than :data:`GAP_TOL`:
    a resonance, notch or roll-off the points do not resolve, i.e. not constrained by the data
    (consecutive such gaps are merged into one band)."""
    f = np.asarray(f_hz, float)
    if f.size < 2:
        return []
    t = np.linspace(0.0, 1.0, n)
    grid = f[:-1, None] * (f[1:, None] / f[:-1, None]) ** t[None, :]
    h = zpk_response(zeros, poles, k, grid.ravel(), delay_s).reshape(grid.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        L = np.log(np.abs(h)) + 1j * np.unwrap(np.angle(h), axis=1)
    dev = L - (L[:, :1] + (L[:, -1:] - L[:, :1]) * t[None, :])
    bad = np.abs(dev).max(axis=1) > GAP_TOL
    out = []
    for i, j in true_runs(bad):
        d = dev[i : j + 1]
        out.append(f"between the points at {f[i]:.4g}-{f[j + 1]:.4g} Hz the model departs up to "
                   f"{20 / np.log(10) * np.abs(d.real).max():.1f} dB / "
                   f"{np.degrees(np.abs(d.imag).max()):.0f} deg from a smooth path between its "
                   "values at the points: not constrained by the data there")
    return out


def _root_sigmas(res: NlsResult, cov: NDArray) -> tuple[NDArray, NDArray, float, float | None]:
    """1-sigma of roots (re + 1j*im), gain and delay in normalised units."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    st = res.structure
    i = 0
    zs: list[complex] = []
    for _ in range(st.n_real_zeros):
        zs.append(complex(sd[i], 0.0))
        i += 1
    pair_z = res.zeros[st.n_real_zeros :: 2]
    for z in pair_z:
        v = complex(sd[i], abs(z.imag) * sd[i + 1])
        zs += [v, v]
        i += 2
    ps: list[complex] = []
    for p in res.poles[: st.n_real_poles]:
        ps.append(complex((abs(p.real) if st.stable else 1.0) * sd[i], 0.0))
        i += 1
    c = 0.5 / st.q_max
    for p in res.poles[st.n_real_poles :: 2]:
        if st.stable:  # re = -(e^a + c im), im = e^b
            g = np.array([-(abs(p.real) - c * abs(p.imag)), -c * abs(p.imag)])
            s_re = float(np.sqrt(max(g @ cov[i : i + 2, i : i + 2] @ g, 0.0)))
        else:
            s_re = sd[i]
        v = complex(s_re, abs(p.imag) * sd[i + 1])
        ps += [v, v]
        i += 2
    k_sig = abs(res.k) * sd[i]
    tau_sig = sd[i + 1] if st.fit_delay else None
    return np.array(zs, complex), np.array(ps, complex), float(k_sig), tau_sig


@dataclass(frozen=True)
class Built:
    """A fitted model not yet announced: ``where`` names it in messages, ``notes`` are the
    warnings besides the verdict (weights too large)."""

    model: PlantModel
    where: str
    notes: tuple[str, ...] = ()


def announce(built: Built, accept_failed: bool, hint: str = "") -> PlantModel:
    """Warn the verdict and notes of ``built`` (:class:`FitQualityWarning`, from the caller of
    :func:`~nestdesign.fit.fit_plant`); a ``failed`` verdict then raises :class:`FitError`
    unless ``accept_failed`` (``hint``, the remedy, is appended to its message)."""
    for note in built.notes:
        warnings.warn(f"{built.where}: {note}", FitQualityWarning, stacklevel=3)
    st = built.model.stats
    if st.verdict == "failed":
        msg = f"{built.where}: {st.verdict_detail}" + (f"; {hint}" if hint else "")
        warnings.warn(msg, FitQualityWarning, stacklevel=3)
        if not accept_failed:
            raise FitError(msg + " (pass accept_failed=True to get the model anyway)")
    elif st.verdict == "usable":
        warnings.warn(f"{built.where}: {st.verdict_detail}", FitQualityWarning, stacklevel=3)
    return built.model


def build_model(resp, chosen: Candidate, reached: bool, cands, prob: Problem, wts: Weights,
                fz, fp, settings: dict[str, Any], seed: int,
                extra_flags: list[str] = ()) -> Built:
    """Assemble the :class:`PlantModel` (rad/s, covariance, statistics, verdict); nothing is
    warned or raised here (see :func:`announce`)."""
    res: NlsResult = chosen.result
    w0 = prob.w0
    J = res.jac
    scale = max(1.0, chosen.chi2_dof) if wts.absolute else chosen.chi2_dof
    try:
        cov = np.linalg.pinv(J.T @ J) * scale
    except np.linalg.LinAlgError:
        cov = np.full((J.shape[1], J.shape[1]), np.nan)
    zsig, psig, ksig, tsig = _root_sigmas(res, cov)
    nz_tot, np_tot = res.zeros.size + fz.size, res.poles.size + fp.size
    gain_scale = w0 ** (np_tot - nz_tot)
    zeros = np.concatenate([res.zeros * w0, fz])
    poles = np.concatenate([res.poles * w0, fp])
    zs = np.concatenate([zsig * w0, np.zeros(fz.size, complex)])
    ps = np.concatenate([psig * w0, np.zeros(fp.size, complex)])
    r = log_residual(prob.s, np.log(prob.h), res.zeros, res.poles, res.k, res.tau)
    rel = np.abs(np.exp(r) - 1.0)
    rms, mx = float(np.sqrt(np.mean(rel**2))), float(np.max(rel))
    label = resp._label()
    meaningful = wts.kind != "uniform"
    stat = wts.stat_sigma if wts.stat_sigma is not None else wts.sigma
    verdict = judge(resp.f_hz, r, res.sigma, chi2_dof=chosen.chi2_dof,
                    passes=reached and chosen.passes, weights_kind=wts.kind,
                    meaningful=meaningful,
                    stat_dominates=bool(np.median(stat) > wts.floor),
                    whiteness_z=chosen.white_z)
    flags = list(extra_flags) + root_flags(zeros, poles, resp.band_hz, prob.q_max,
                                           n_fixed=(fz.size, fp.size))
    flags += gap_flags(zeros, poles, res.k * gain_scale, res.tau / w0,
                       resp.f_hz)
    where = f"{label}: {chosen.nz} zeros / {chosen.np_} poles"
    notes = ()
    if verdict.weights_too_large_by is not None:
        notes = (f"chi2/dof = {chosen.chi2_dof:.3g} is far below 1: the {wts.kind} weights "
                 f"are too large by ~{verdict.weights_too_large_by:.2g}x (sigma overstated)",)
    stats = FitStats(
        n_points=resp.n_points,
        n_params=chosen.n_params,
        chi2=chosen.chi2,
        dof=chosen.dof,
        chi2_dof=chosen.chi2_dof,
        weights=wts.kind,
        absolute=wts.absolute,
        reached_noise_floor=reached,
        whiteness_z=chosen.white_z,
        rms_rel_error=rms,
        max_rel_error=mx,
        orders_tried=tuple(
            {"nz": c.nz, "np": c.np_, "chi2_dof": round(float(c.chi2_dof), 6),
             "whiteness_z": round(float(c.white_z), 3), "bic": round(float(c.bic()), 3),
             "passes": bool(c.passes)}
            for c in best_per_order(cands)
        ),
        verdict=verdict.verdict,
        verdict_detail=verdict.detail,
        worst_band_hz=verdict.worst_band_hz,
        flags=tuple(flags),
        deweighted=wts.deweighted,
        systematic_floor=wts.floor,
        f_hz=resp.f_hz.copy(),
        residual=r,
        sigma=res.sigma.copy(),
    )
    return Built(PlantModel(
        zeros=zeros,
        poles=poles,
        k=res.k * gain_scale,
        delay_s=res.tau / w0,
        band_hz=resp.band_hz,
        stats=stats,
        zeros_sigma=zs,
        poles_sigma=ps,
        k_sigma=ksig * gain_scale,
        delay_sigma_s=None if tsig is None else tsig / w0,
        fit_covariance=FitCovariance(
            names=tuple(res.structure.names()), x=res.x, matrix=cov, w0_rad_s=w0,
            structure={k: getattr(res.structure, k) for k in (
                "n_real_zeros", "n_pair_zeros", "n_real_poles", "n_pair_poles", "fit_delay", "stable", "q_max")},
            fixed_zeros_rad_s=fz, fixed_poles_rad_s=fp),
        provenance=provenance_record(resp.source, settings, seed),
        name=resp.name,
    ), where, notes)
