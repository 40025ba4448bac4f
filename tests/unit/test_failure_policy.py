"""One failure policy: the exception hierarchy, the one name lookup, the shared checks,
saved results that are not what they claim, and configuration types (issue 16 defect 8).
"""

import ast
import pathlib

import casadi as ca
import numpy as np
import pytest

import design
import symrotor
import trim
from symrotor.core import checks, errors
from symrotor.core.errors import (
    ConfigurationError,
    ResultFileError,
    SimulationError,
    SymrotorError,
    TrimError,
    TuningError,
    UnknownNameError,
    ValidationError,
)
from symrotor.core.model import SymbolicModel

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_every_error_is_a_symrotor_error_and_keeps_its_builtin_type():
    for cls in (ValidationError, ConfigurationError, UnknownNameError, ResultFileError):
        assert issubclass(cls, SymrotorError) and issubclass(cls, ValueError)
    assert issubclass(UnknownNameError, KeyError)
    for cls in (TrimError, SimulationError, TuningError):
        assert issubclass(cls, SymrotorError) and issubclass(cls, RuntimeError)
    # the former homes hold the same objects
    assert trim.TrimError is TrimError and design.TuningError is TuningError
    assert symrotor.SimulationError is SimulationError
    from symrotor.model import UnknownNameError as old_home
    assert old_home is UnknownNameError


def _toy_model():
    x, u, t = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("t")
    f = ca.Function("f", [x, u, t], [ca.vertcat(x[1], u - x[0])])
    g = ca.Function("g", [x, u, t], [x[0]])
    return SymbolicModel(f, g, ("q", "q_dot"), ("force",), ("position",), name="toy")


@pytest.mark.parametrize("error", [
    TrimError("no trim", {"force": 6.7}, "Infeasible_Problem_Detected",
              {"controls": {"theta_0": 0.1}}, 0.015, last_solved={"airspeed": 83.0}),
    SimulationError("stopped at t = 1.5 s", result={"t": [0.0, 1.5]}),
    TuningError("infeasible", result={"margin": -0.2}),
    UnknownNameError("no state named 'x'"),
    ValidationError("airspeed must be >= 0 m/s, got -1"),
])
def test_every_error_pickles_with_its_message_and_what_it_carries(error):
    # A worker process (process pool, Dask) sends its errors pickled: the caller must
    # get the same class, message and attached data (TrimError's __init__ takes more
    # than the message: the default pickling called it with the message alone).
    import pickle

    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error)
    assert back.args == error.args and vars(back) == vars(error)


def test_one_name_lookup_for_models_simulations_linear_systems_and_designs():
    from symrotor.dynamics.linearization import _select
    from symrotor.dynamics.simulation import simulate
    from symrotor.periodic.system import PeriodicSystem

    model = _toy_model()
    res = simulate(model, [1.0, 0.0], 0.2, [0.0], dt=0.1)
    plant = PeriodicSystem.from_trigonometric(np.array([[0.0, 1.0], [-1.0, -0.1]]),
                                              period=1.0, state_names=("q", "q_dot"))
    cases = [
        (lambda: model.state_index("w"), "state", "w", "q, q_dot"),
        (lambda: model.input_index("thrust"), "input", "thrust", "force"),
        (lambda: model.output_index("lift"), "output", "lift", "position"),
        (lambda: res.state("w"), "state", "w", "q, q_dot"),
        (lambda: res.input("thrust"), "input", "thrust", "force"),
        (lambda: res.signal("lift"), "signal", "lift", "q, q_dot, position, force"),
        (lambda: simulate(model, [1.0, 0.0], 0.1, {"thrust": 1.0}), "input", "thrust",
         "force"),
        (lambda: _select(model.output_names, ["lift"], "output", ()), "output", "lift",
         "position"),
        (lambda: plant.floquet().participation(["w"]), "state", "w", "q, q_dot"),
    ]
    for call, kind, name, valid in cases:
        with pytest.raises(UnknownNameError) as info:
            call()
        message = str(info.value)
        assert message.startswith(f"unknown {kind} name {name!r}"), message
        assert message.endswith(f"valid names: {valid}"), message


def test_no_other_name_lookup_builds_an_unknown_name_message():
    """The lookup is written once: no module but core/checks.py formats 'unknown ... name'
    messages or raises UnknownNameError itself (design/closed_loop.py re-raises one with
    the names of both systems)."""
    allowed = {ROOT / "symrotor/core/checks.py", ROOT / "design/closed_loop.py"}
    offenders = []
    for path in [*ROOT.glob("symrotor/**/*.py"), *ROOT.glob("trim/*.py"),
                 *ROOT.glob("design/**/*.py")]:
        if path in allowed:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and node.exc is not None:
                call = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if getattr(call, "id", None) == "UnknownNameError":
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
            if isinstance(node, ast.JoinedStr):
                text = "".join(v.value for v in node.values if isinstance(v, ast.Constant))
                if text.startswith("unknown ") and " name " in text:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders


@pytest.mark.parametrize("call, message", [
    (lambda: checks.finite_number(float("nan"), "--speed", low=0, unit="kt"),
     "--speed must be >= 0 kt, got nan"),
    (lambda: checks.finite_number("3", "alpha", low=0, low_open=True),
     r"alpha must be a number \(> 0\), got '3'"),
    (lambda: checks.finite_number(2.0, "r", low=0, high=1), r"r must be in \[0, 1\], got 2"),
    (lambda: checks.integer(2.5, "--max-iter", low=0),
     r"--max-iter must be an integer \(>= 0\), got 2.5"),
    (lambda: checks.integer(-1, "--max-iter", low=0), "--max-iter must be an integer >= 0"),
    (lambda: checks.airspeeds([10, -1], "--speeds", maximum=212.2, unit="kt"),
     r"--speeds must be in \[0, 212.2\] kt, got -1"),
    (lambda: checks.airspeeds([], "airspeeds", maximum=100.0), "at least one airspeed"),
])
def test_shared_checks_name_the_parameter_and_the_range(call, message):
    with pytest.raises(ValidationError, match=message):
        call()


def test_output_path_checks_refuse_paths_under_files_and_directories(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(ValidationError, match="afile is a file, not a directory"):
        checks.output_file(afile / "x.npz", "--save")
    with pytest.raises(ValidationError, match="is a directory, not a file"):
        checks.output_file(tmp_path, "--save")
    with pytest.raises(ValidationError, match="exists and is not a directory"):
        checks.output_directory(afile, "--out")
    assert checks.output_file(tmp_path / "new" / "deeper" / "x.npz", "--save").name == "x.npz"
    assert not (tmp_path / "new").exists()  # checked, not created
    assert list(tmp_path.iterdir()) == [afile]  # the write probe leaves nothing behind


def test_a_foreign_or_tampered_npz_names_the_file_and_what_is_wrong(tmp_path):
    from symrotor.periodic.system import FloquetResult, PeriodicSystem

    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.ones(3))
    with pytest.raises(ResultFileError, match="foreign.npz is not a saved symrotor result"):
        FloquetResult.load(foreign)
    plant = PeriodicSystem.from_trigonometric(np.array([[-1.0]]), period=1.0)
    saved = plant.floquet().save(tmp_path / "floquet.npz")
    with pytest.raises(ResultFileError, match="floquet.npz holds a FloquetResult, not a "
                                              "PeriodicSystem"):
        PeriodicSystem.load(saved)
    # drop one array of the archive: the metadata points at a missing entry
    with np.load(saved) as data:
        kept = {k: data[k] for k in data.files if k != "root.exponents"}
    tampered = tmp_path / "tampered.npz"
    np.savez(tampered, **kept)
    with pytest.raises(ResultFileError, match="tampered.npz is not a valid saved "
                                              "FloquetResult: KeyError"):
        FloquetResult.load(tampered)
    (tmp_path / "garbage.npz").write_bytes(b"not a zip archive")
    with pytest.raises(ResultFileError, match="garbage.npz is not a valid saved"):
        FloquetResult.load(tmp_path / "garbage.npz")


@pytest.mark.parametrize("doc, message", [
    ({"rotor": {"n_blades": 4.5}}, r"rotor.n_blades must be an integer in \[2, 8\]"),
    ({"blade": {"n_elements": 2.5}}, r"blade.n_elements must be an integer in \[2, 100\]"),
    ({"rotor": {"n_blades": True}}, "rotor.n_blades must be an integer"),
    ({"rotor": 5}, r"\[rotor\] must be a table of keys"),
    ({"rotor": {"airfoil": 5}}, "rotor.airfoil must be a string, got 5"),
    ({"fuselage": {"mass": "heavy"}}, "fuselage.mass must be a number in"),
])
def test_configuration_types_are_checked_like_ranges(doc, message):
    from symrotor.physics.params import config_from_dict

    with pytest.raises(ConfigurationError, match=message):
        config_from_dict(doc)


def test_a_bad_configuration_file_names_the_file(tmp_path):
    from symrotor.physics.params import load_config

    bad = tmp_path / "bad.toml"
    bad.write_text("[rotor]\nn_blades = 4.5\n")
    with pytest.raises(ConfigurationError, match="bad.toml: .*n_blades must be an integer"):
        load_config(bad)
    bad.write_text("[rotor\n")
    with pytest.raises(ConfigurationError, match="bad.toml is not valid TOML"):
        load_config(bad)


def test_errors_module_lists_every_class():
    assert set(errors.__all__) == {name for name, obj in vars(errors).items()
                                   if isinstance(obj, type) and issubclass(obj, Exception)}
