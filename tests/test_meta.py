"""Meta-tests: every public callable is documented, keyword arguments are checked, the CLI lists its commands.

"Public" is everything in the ``__all__`` of ``nestdesign`` and of every subpackage (each
``__init__`` of ``nestdesign.*``), as python-control's ``docstrings_test.py`` / ``kwargs_test.py``
do for their package: a docstring on every name, a numpydoc ``Parameters`` section naming every
parameter of every function, and no ``**kwargs`` that could swallow a misspelt keyword.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import nestdesign
from nestdesign.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]


def _packages() -> list:
    """``nestdesign`` and every subpackage, imported (an import error fails collection, as it should)."""
    out = [nestdesign]
    for info in pkgutil.walk_packages(nestdesign.__path__, "nestdesign."):
        if info.ispkg:
            out.append(importlib.import_module(info.name))
    return out


#: "package.name" of every ``__all__`` entry that cannot be resolved (see test_all_names_resolve)
UNRESOLVED: list[str] = []


def _public() -> dict[str, object]:
    """Qualified name -> object for every callable in a package ``__all__`` defined in nestdesign."""
    found: dict[str, object] = {}
    for pkg in _packages():
        for name in getattr(pkg, "__all__", ()):
            try:
                obj = getattr(pkg, name)
            except (AttributeError, ImportError) as exc:  # a lazy export whose module is missing
                UNRESOLVED.append(f"{pkg.__name__}.{name} ({exc})")
                continue
            if not callable(obj) or not getattr(obj, "__module__", "").startswith("nestdesign"):
                continue  # constants, and typing helpers re-exported for annotations
            found.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return found


PUBLIC = _public()
FUNCTIONS = {k: v for k, v in PUBLIC.items() if inspect.isfunction(v)}

#: functions whose docstring has no complete ``Parameters`` section yet, by owner (the list may only
#: shrink: a name that becomes documented, or goes away, fails ``test_todo_list_is_current``)
PARAMETERS_TODO = frozenset(
    """
    nestdesign.analysis.core.analyze_loop
    nestdesign.analysis.loops.loops_of_axis nestdesign.analysis.margins.disk_margin_ranges
    nestdesign.analysis.requirements.asd_function nestdesign.analysis.requirements.gain_peaks_above
    nestdesign.analysis.requirements.goal_names nestdesign.analysis.requirements.mask_asd
    nestdesign.analysis.sampled.margin_deltas nestdesign.analysis.sampled.nyquist_grid
    nestdesign.export.coefficient_set.coefficients_from_design
    nestdesign.export.coefficient_set.module_name nestdesign.export.design.load_design
    nestdesign.export.fixedpoint.filter_form nestdesign.export.fixedpoint.form_response
    nestdesign.export.fixedpoint.from_form nestdesign.export.fixedpoint.parse_format
    nestdesign.export.fixedpoint.section_poles nestdesign.export.fixedpoint.to_form
    nestdesign.export.fixedpoint.validate_sos nestdesign.export.formats.c.parse_c_header
    nestdesign.export.formats.c.render_c_header nestdesign.export.formats.csv.parse_csv
    nestdesign.export.formats.csv.render_csv nestdesign.export.formats.fixed.parse_fixed
    nestdesign.export.formats.fixed.render_fixed nestdesign.export.formats.json.compact_json
    nestdesign.export.formats.json.parse_json nestdesign.export.formats.json.render_json
    nestdesign.io.registry.measurement_path nestdesign.io.registry.read_raw
    nestdesign.lti.grid.check_grid nestdesign.lti.grid.densify nestdesign.lti.grid.refine_extrema
    nestdesign.lti.hold.decimator_response nestdesign.lti.hold.hold_and_delay
    nestdesign.lti.hold.hold_response nestdesign.lti.plant_c2d.modal_realization
    nestdesign.lti.plant_c2d.zoh_state_space nestdesign.lti.sos.group_roots
    nestdesign.lti.sos.quad_at nestdesign.lti.sos.sos_to_zpk nestdesign.lti.sos.z_minus_one
    nestdesign.lti.stability.detect_integrators nestdesign.lti.stability.nyquist_contour
    nestdesign.lti.stability.pade_order_for nestdesign.lti.stability.pade_zpk
    nestdesign.lti.stability.winding nestdesign.lti.zpk.format_roots_hz
    nestdesign.lti.zpk.pair_conjugates nestdesign.lti.zpk.root_to_hz_q
    nestdesign.lti.zpk.zpk_response nestdesign.lti.zpk.zpk_response_z
   
    nestdesign.sim.discrete.build_closed_dws_loop
    nestdesign.sim.discrete.cic_decimate nestdesign.sim.discrete.cic_kernel
    nestdesign.sim.noise.fullrate_noise_outputs nestdesign.sim.engines.run_events
    nestdesign.sim.engines.run_fullrate nestdesign.sim.noise.synth_noise_outputs
    nestdesign.sim.noise.white_noise_fullrate nestdesign.sim.from_spec.axis_config_from_spec
    nestdesign.sim.from_spec.configs_from_spec nestdesign.sim.from_spec.jitter_from_spec
    nestdesign.sim.from_spec.load_any_spec nestdesign.sim.from_spec.ttl_from_spec
    nestdesign.sim.from_spec.with_coefficients nestdesign.sim.jitter.grace_fo_jitter_asd
    nestdesign.sim.jitter.read_jitter_file nestdesign.spec.compensators.block_zpk
    nestdesign.spec.compensators.compensator_zpk nestdesign.spec.load.load_spec_dict
    nestdesign.spec.load.resolve_yaml
    """.split()
)

_SECTION = re.compile(r"^(Parameters|Other Parameters)\n-{3,}\n(.*?)(?=^\S[^\n]*\n-{3,}\n|\Z)", re.S | re.M)


def _documented_parameters(doc: str) -> set[str] | None:
    """Names listed in the numpydoc parameter sections (``a, b : type`` lines); None without one."""
    sections = _SECTION.findall(doc)
    if not sections:
        return None
    names: set[str] = set()
    for _, body in sections:
        for line in body.splitlines():
            if line and not line[0].isspace():
                names.update(p.strip().lstrip("*") for p in line.split(" : ")[0].rstrip(":").split(","))
    return names


def _parameters(func) -> list[str]:
    return [
        p.name
        for p in inspect.signature(func).parameters.values()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and not p.name.startswith("_")
    ]


def test_the_walk_finds_the_public_api():
    # the entry points of every stage are among the names checked
    for name in ("read_response", "fit_plant", "load_spec", "analyze", "tune", "simulate",
                 "write_report", "write_coefficients", "lpsd", "plot_bode"):
        assert any(k.endswith(f".{name}") for k in PUBLIC), name
    assert len(FUNCTIONS) > 150 and len(PUBLIC) > 200


def test_all_names_resolve():
    assert not UNRESOLVED, f"names in __all__ that do not import: {UNRESOLVED}"


@pytest.mark.parametrize("qualname", sorted(PUBLIC))
def test_public_names_are_documented(qualname):
    doc = inspect.getdoc(PUBLIC[qualname])
    assert doc and len(doc) > 20, f"{qualname} has no docstring"


@pytest.mark.parametrize(
    "qualname", sorted(k for k in set(FUNCTIONS) - PARAMETERS_TODO if _parameters(FUNCTIONS[k]))
)
def test_every_parameter_is_documented(qualname):
    func = FUNCTIONS[qualname]
    documented = _documented_parameters(inspect.getdoc(func) or "")
    params = _parameters(func)
    assert documented is not None, f"{qualname}: no numpydoc Parameters section"
    missing = [p for p in params if p not in documented]
    assert not missing, f"{qualname}: parameters not documented: {missing}"
    varkw = [p.name for p in inspect.signature(func).parameters.values() if p.kind is p.VAR_KEYWORD]
    stale = documented - set(params) - set(varkw) - {"args", "kwargs"}
    assert not stale, f"{qualname}: documents parameters it does not have: {sorted(stale)}"


def test_todo_list_is_current():
    gone = sorted(PARAMETERS_TODO - set(FUNCTIONS))
    assert not gone, f"no longer public functions, remove from PARAMETERS_TODO: {gone}"
    done = sorted(
        k
        for k in PARAMETERS_TODO
        if not _parameters(FUNCTIONS[k])
        or (_documented_parameters(inspect.getdoc(FUNCTIONS[k]) or "") or set()) >= set(
            _parameters(FUNCTIONS[k])
        )
    )
    assert not done, f"documented now, remove from PARAMETERS_TODO: {done}"


def _plant_model_call():
    from nestdesign.plant import PlantModel

    return PlantModel(zeros=[], poles=[], k=1.0, colour="blue")


def _comp_block_call():
    from nestdesign.spec.blocks import CompBlock

    return CompBlock(type="gain", k=1.0, kk=2.0)


def _plant_block_call():
    from nestdesign.spec.blocks import PlantBlock

    return PlantBlock(type="gain", k=1.0, kk=2.0)


def _robust_tune_call():
    from nestdesign.robust import robust_tune
    from nestdesign.spec import load_spec

    return robust_tune(load_spec(ROOT / "specs" / "grace-fo-nested.yaml"), strats=2)  # the keyword is starts


#: every public callable with ``**kwargs`` and a call with a misspelt keyword that must raise
KWARGS_CHECKS = {
    "nestdesign.plant.model.PlantModel": _plant_model_call,
    "nestdesign.spec.blocks.CompBlock": _comp_block_call,
    "nestdesign.spec.blocks.PlantBlock": _plant_block_call,
    "nestdesign.robust.tuning.robust_tune": _robust_tune_call,
}


def _has_var_keyword(obj) -> bool:
    if getattr(obj, "_is_protocol", False):
        return False  # a typing.Protocol is an interface, never instantiated
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return False
    return any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())


def test_every_var_keyword_callable_has_an_unknown_keyword_check():
    with_kwargs = {k for k, v in PUBLIC.items() if _has_var_keyword(v)}
    assert with_kwargs == set(KWARGS_CHECKS), (
        f"**kwargs callables without a check in KWARGS_CHECKS: {sorted(with_kwargs - set(KWARGS_CHECKS))}; "
        f"checks of callables that no longer take **kwargs: {sorted(set(KWARGS_CHECKS) - with_kwargs)}"
    )


@pytest.mark.parametrize("qualname", sorted(KWARGS_CHECKS))
def test_var_keyword_callables_reject_unknown_keywords(qualname):
    # TypeError as Python raises for a plain signature; ValueError from pydantic's validation
    with pytest.raises((TypeError, ValueError)) as info:
        KWARGS_CHECKS[qualname]()
    assert any(w in str(info.value) for w in ("colour", "kk", "strats")), str(info.value)


def test_public_functions_reject_unknown_keywords():
    resp = nestdesign.FrequencyResponse([1.0, 2.0], [1.0, 0.5])
    with pytest.raises(TypeError):
        nestdesign.fit_plant(resp, colour="blue")
    with pytest.raises(TypeError):
        nestdesign.read_response("x.txt", fromat="csv")
    with pytest.raises(TypeError):
        nestdesign.FrequencyResponse([1.0], [1.0], coherance=[1.0])


def test_cli_lists_every_command():
    text = build_parser().format_help()
    for cmd in ("inspect", "fit", "fit-matrix", "show", "schema", "analyze", "export"):
        assert cmd in text
