"""design.envelope and ``symrotor envelope`` (issue 15): Dask, zarr, resume, margins, bad input.

One module-scoped LocalCluster of two workers and a 2 x 1 x 2 grid (two airspeeds, one
mass, two altitudes: two tasks). The reference of the distributed run is the serial
run of the same configurations in this process (:func:`run_configuration`), point by
point; the power margin is checked against the configuration's ratings and the
engine power of an independent trim; the stall margin against the airfoil table.
"""

import json
import os
import pickle
import signal
import subprocess
import sys
import time

import distributed  # the extra symrotor[dask]; make test installs it
import numpy as np
import pytest
import xarray as xr

from design.cli import main
from design.envelope import EnvelopeGrid, connect, envelope, run_configuration
from symrotor.core.errors import ValidationError
from symrotor.core.labelled import DIMENSION_UNITS
from trim.sweep import TRIM_VARIABLES

GRID = EnvelopeGrid(airspeeds_kts=(40.0, 60.0), masses_kg=(2200.0,), altitudes_m=(0.0, 1500.0))


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


@pytest.fixture(scope="module")
def distributed_run(client, tmp_path_factory):
    store = tmp_path_factory.mktemp("envelope") / "grid.zarr"
    result = envelope(GRID, store, client=client, progress=False)
    return result, result.to_xarray()


@pytest.mark.slow
def test_two_workers_equal_the_serial_run(distributed_run):
    result, ds = distributed_run
    assert result.computed == 2 and result.kept == 0 and result.workers == 2
    assert not result.failures and ds["done"].values.all()
    for j, _ in enumerate(GRID.altitudes_m):
        serial = run_configuration(GRID, 0, j)  # this process: no Dask, no store
        point = ds.isel(mass_kg=0, altitude_m=j)
        assert serial.failures == ("", "")
        for k, (name, unit, _) in enumerate(TRIM_VARIABLES):
            tol = 1e-10 if unit == "deg" else 1e-9  # [deg] controls and attitudes; [kW]
            np.testing.assert_allclose(point[name].values, serial.trim[:, k], rtol=0,
                                       atol=tol)
        np.testing.assert_allclose(point["exponent_real"].values, serial.exponents.real,
                                   rtol=0, atol=1e-9)  # [1/s]
        np.testing.assert_allclose(point["exponent_imag"].values, serial.exponents.imag,
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(point["stall_margin"].values, serial.stall_margin,
                                   rtol=0, atol=1e-10)
        # a task's result holds numbers and arrays only: no CasADi object travels
        assert b"casadi" not in pickle.dumps(serial)


@pytest.mark.slow
def test_each_worker_built_its_model_once(distributed_run, client):
    from design.envelope import worker_model

    info = client.run(lambda: tuple(worker_model.cache_info())[:2])  # (hits, misses)
    assert all(misses <= 1 for _, misses in info.values())  # at most one build per worker
    assert sum(hits + misses for hits, misses in info.values()) == 2  # one call per task


@pytest.mark.slow
def test_store_coordinates_units_and_margins(distributed_run):
    result, ds = distributed_run
    for dim, values in (("airspeed_kts", GRID.airspeeds_kts), ("mass_kg", GRID.masses_kg),
                        ("altitude_m", GRID.altitudes_m)):
        np.testing.assert_array_equal(ds[dim].values, values)  # round trip through zarr
        assert ds[dim].attrs["units"] == DIMENSION_UNITS[dim]
    assert ds["collective"].attrs["units"] == "deg"
    assert ds["exponent_real"].attrs["units"] == "1/s"
    assert ds["power_margin"].attrs["units"] == "kW"
    # the margin is the two engines' maximum continuous rating (2 x 287 kW, bo105.toml)
    # minus the engine power required
    np.testing.assert_allclose(ds["power_margin"].values, 574.0 - ds["engine_power"].values,
                               rtol=1e-12)
    assert np.all(ds["max_real"].values == ds["exponent_real"].max("mode").values)
    # thinner air at 1500 m: more collective and a smaller stall margin at equal weight
    low, high = (ds.isel(mass_kg=0, altitude_m=j) for j in (0, 1))
    assert np.all(high["collective"] > low["collective"])
    assert np.all(high["stall_margin"] < low["stall_margin"])
    assert np.all((ds["stall_margin"] > 0) & (ds["stall_margin"] < 14))  # [deg]
    assert json.loads(ds.attrs["grid"]) == GRID.document()


@pytest.mark.slow
def test_stall_margin_against_the_table():
    """At the section of smallest margin the table's c_l at the stall angle is its
    maximum there: a finer search than stall_angle's own."""
    from symrotor.physics.airfoil import load_airfoil

    table = load_airfoil()
    mach = np.array([0.3, 0.5, 0.7])
    stall = table.stall_angle(mach)
    for m, a in zip(mach, stall, strict=True):
        alphas = np.linspace(0.0, a + np.radians(3.0), 20001)
        cl = table.evaluate(alphas, m)[0]
        assert abs(alphas[np.argmax(cl)] - a) < 2 * (alphas[1] - alphas[0])
    # c_l,max falls with Mach (Leishman-Beddoes, README). References: the generating
    # procedure's first maxima (scripts/make_airfoil_tables.py, section_coefficients on a
    # 1e-4 deg grid: 1.4492 / 1.1024 / 0.7262) and the largest tabulated value near them
    # (knots 0.5 deg apart: 1.4410 / 1.0992 / 0.7081). The interpolant passes through the
    # knots, so its maximum is at least the latter; it may not overshoot the procedure's
    # peak by more than the knots fall short of it.
    peak = np.array([1.4492, 1.1024, 0.7262])
    at_knots = np.array([1.4410, 1.0992, 0.7081])
    cl_max = table.evaluate(stall, mach)[0]
    assert np.all(cl_max >= at_knots - 1e-4) and np.all(cl_max <= 2 * peak - at_knots)
    assert np.all(np.diff(cl_max) < 0)


@pytest.mark.slow
def test_sigint_keeps_finished_points_and_a_rerun_completes_the_rest(client, tmp_path):
    """``symrotor envelope --scheduler`` (this module's cluster, its workers warm) on four
    configurations, Ctrl-C once the first is written: exit 130, the store opens with the
    finished configurations complete and the others empty; a rerun computes only those."""
    store = tmp_path / "interrupted.zarr"
    altitudes = (0.0, 500.0, 1000.0, 1500.0)
    cmd = [sys.executable, "-m", "symrotor", "envelope", "--speeds", "40", "--masses",
           "2200", "--altitudes", ",".join(map(str, altitudes)), "--scheduler",
           client.scheduler.address, "--out", str(store)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines = []
    for line in proc.stderr:  # wait until the first configuration is in the store
        lines.append(line)
        if "[1/4]" in line:
            proc.send_signal(signal.SIGINT)
            break
    else:
        pytest.fail("the run ended before its first configuration: " + "".join(lines))
    _, rest = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(lines) + rest
    assert "interrupted" in rest
    with xr.open_zarr(store, consolidated=False) as ds:
        kept = ds.load()
    done = kept["done"].values[0]
    assert 1 <= done.sum() < len(altitudes)  # two workers: the next ones were running
    collective = kept["collective"].values[0, 0]
    assert np.all(np.isfinite(collective[done])) and np.all(np.isnan(collective[~done]))
    grid = EnvelopeGrid((40.0,), (2200.0,), altitudes)
    rerun = envelope(grid, store, client=client, progress=False)
    assert rerun.kept == done.sum() and rerun.computed == len(altitudes) - done.sum()
    after = rerun.to_xarray()
    assert after["done"].values.all()
    xr.testing.assert_identical(after.isel(altitude_m=np.nonzero(done)[0]),
                                kept.isel(altitude_m=np.nonzero(done)[0]))


@pytest.mark.slow
def test_rerun_of_a_finished_store_computes_nothing(distributed_run, client):
    result, ds = distributed_run
    again = envelope(GRID, result.store, client=client, progress=False)
    assert again.computed == 0 and again.kept == 2
    xr.testing.assert_identical(again.to_xarray(), ds)


@pytest.mark.slow
def test_closed_loop_cases_fan_out_and_equal_the_study_path(client, tmp_path):
    """With --r each point's HHC loop per weight is a task of its own; the reference is
    the study's path in this process (design.study.prepare_speed: trim, linearize with
    the IBC inputs and CG outputs, HTF T-matrix; then the compensator of each R)."""
    from design.closed_loop import closed_loop, closed_loop_stability
    from design.hhc import hhc_gain, mimo_compensator
    from design.study import prepare_speed
    from design.tmatrix import CG_OUTPUTS, IBC_INPUTS
    from symrotor import default_helicopter
    from symrotor.core.units import isa_density, isa_speed_of_sound

    grid = EnvelopeGrid((80.0,), (2200.0,), (0.0,), (0.0, 100.0))
    run = envelope(grid, tmp_path / "closed.zarr", client=client, progress=False)
    ds = run.to_xarray()
    assert not run.failures and ds["done"].values.all()
    assert ds["closed_loop_max_real"].dims == ("airspeed_kts", "mass_kg", "altitude_m", "r")
    np.testing.assert_array_equal(ds["r"].values, [0.0, 100.0])
    assert ds["closed_loop_failure"].values.ravel().tolist() == ["", ""]
    # altitude 0 m is the ISA sea level (speed of sound 340.294 m/s, not bo105.toml's 340.3)
    model = default_helicopter().with_parameters(
        fuselage={"mass": 2200.0}, environment={"density": isa_density(0.0),
                                                "speed_of_sound": isa_speed_of_sound(0.0)})
    setup = prepare_speed(80.0, model=model, drag_scale=1.0, progress=False)
    for n, r in enumerate(grid.r_values):
        K = hhc_gain(setup.t_matrix.matrix, None, r)
        comp = mimo_compensator(K, per_rev=4, rotor_speed=model.rotor_speed,
                                measured_names=CG_OUTPUTS, input_names=IBC_INPUTS)
        expected = closed_loop_stability(closed_loop(setup.plant, comp)).max_real
        # the same plant and compensator: the monodromy's rtol 1e-9 on multipliers near 1
        # over the fixed-frame period (0.035 s) is 3e-8 1/s per exponent
        assert abs(float(ds["closed_loop_max_real"].values.ravel()[n]) - expected) < 1e-7
    # the open-loop exponents of that plant are the store's (one linear model serves both)
    np.testing.assert_allclose(ds["exponent_real"].values.ravel(),
                               setup.open_loop.exponents.real, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_cli_json_of_a_resumed_store(distributed_run, capsys):
    result, _ = distributed_run
    code = main(["envelope", "--speeds", "40,60", "--masses", "2200", "--altitudes", "0,1500",
                 "--workers", "0", "--out", str(result.store), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)  # stdout holds the one document
    assert doc["configurations_computed"] == 0 and doc["configurations_kept"] == 2
    assert doc["points"] == 4 and doc["failures"] == {} and doc["masses_kg"] == [2200.0]


@pytest.mark.slow
def test_a_worker_that_dies_loses_only_its_running_task(client, distributed_run, tmp_path):
    """Kill one worker process while both tasks run: Dask runs the lost task again (its
    nanny restarts the worker), and the store equals the undisturbed run."""
    import threading

    _, reference = distributed_run
    pids = client.run(os.getpid)
    killed = []

    def kill_one_when_busy():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            busy = [w for w, keys in client.processing().items() if keys]
            if len(busy) == 2:
                time.sleep(0.3)  # inside the task, not at its start
                # still running? (a task that ended meanwhile would not be lost, and
                # the scheduler might see the death only after the run returned)
                if client.processing().get(busy[0]):
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(busy[0])
                    return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one_when_busy, daemon=True)
    killer.start()
    run = envelope(GRID, tmp_path / "killed.zarr", client=client, progress=False)
    killer.join()
    assert killed, "no worker was killed while both tasks ran"
    assert killed[0] not in client.scheduler_info()["workers"]  # it is gone
    assert run.computed == 2 and not run.failures
    ds = run.to_xarray()
    assert ds["done"].values.all()
    for name in ("collective", "exponent_real", "stall_margin"):
        np.testing.assert_array_equal(ds[name].values, reference[name].values)
    client.wait_for_workers(2, timeout=60)  # the nanny's new worker, for the other tests


def test_failed_points_are_recorded_and_the_run_goes_on(tmp_path, trim_failing_at):
    """Every trim at 40 kt fails (serially in this process, where the failure is
    forced): the point is NaN with its reason, 60 kt is computed, the store is made
    with the full mode axis although the first configuration's first point failed."""
    trim_failing_at(40.0)
    grid = EnvelopeGrid((40.0, 60.0), (2200.0,), (0.0,))
    run = envelope(grid, tmp_path / "failed.zarr", workers=0, progress=False)
    ds = run.to_xarray()
    assert list(run.failures) == ["40 kt, 2200 kg, 0 m"]
    assert "forced failure" in run.failures["40 kt, 2200 kg, 0 m"]
    assert ds["failure"].values.ravel().tolist()[1] == "" and "forced" in str(
        ds["failure"].values.ravel()[0])
    assert np.isnan(ds["collective"].values.ravel()[0])
    assert np.isfinite(ds["collective"].values.ravel()[1])
    assert ds.sizes["mode"] > 30 and ds["done"].values.all()
    code = main(["envelope", "--speeds", "40,60", "--masses", "2200", "--altitudes", "0",
                 "--workers", "0", "--out", str(run.store)])
    assert code == 1  # a resumed store with a failed point: the computation failed


# -- bad input: refused before any work -------------------------------------------------------
@pytest.mark.parametrize(("grid", "words"), [
    (EnvelopeGrid((), (2200.0,), (0.0,)), "airspeeds_kts must hold at least one"),
    (EnvelopeGrid((60.0, 40.0), (2200.0,), (0.0,)), "strictly increasing"),
    (EnvelopeGrid((400.0,), (2200.0,), (0.0,)), "advance ratio <= 0.5"),
    (EnvelopeGrid((40.0,), (2200.0,), (12000.0,)), r"altitudes_m must be in \[0, 11000\] m"),
    (EnvelopeGrid((40.0,), (1e9,), (0.0,)), "fuselage.mass"),
    (EnvelopeGrid((40.0,), (2200.0,), (0.0,), (-1.0,)), "r_values must be >= 0"),
])
def test_bad_grids_are_refused(grid, words, tmp_path):
    with pytest.raises(ValidationError, match=words):
        envelope(grid, tmp_path / "s.zarr", workers=0, progress=False)
    assert not (tmp_path / "s.zarr").exists()


def test_design_envelope_is_the_callable_of_the_issue(tmp_path):
    """``design.envelope(...)`` calls design.envelope.envelope, before and after the
    submodule is imported (the same refusal, before any work)."""
    import design

    bad = EnvelopeGrid((60.0, 40.0), (2200.0,), (0.0,))
    for _ in range(2):
        with pytest.raises(ValidationError, match="strictly increasing"):
            design.envelope(bad, tmp_path / "s.zarr", workers=0, progress=False)
    assert design.envelope.envelope is envelope and "envelope" in dir(design)


def test_unreachable_scheduler_is_refused_before_work(tmp_path):
    start = time.perf_counter()
    with pytest.raises(ValidationError, match="cannot reach the Dask scheduler"):
        envelope(GRID, tmp_path / "s.zarr", scheduler="tcp://127.0.0.1:9", timeout=1.0,
                 progress=False)
    assert time.perf_counter() - start < 10 and not (tmp_path / "s.zarr").exists()


def test_store_of_another_grid_is_refused(tmp_path):
    from design.envelope import _create_store, _template

    store = tmp_path / "other.zarr"
    _create_store(store, _template(EnvelopeGrid((40.0,), (2200.0,), (0.0,)), 3, "bo105"))
    with pytest.raises(ValidationError, match="another grid"):
        envelope(GRID, store, workers=0, progress=False)


@pytest.mark.parametrize(("argv", "words"), [
    (["--masses", "2200", "--altitudes", "0", "--speeds", ""], "--speeds"),
    (["--masses", "2200,2000", "--altitudes", "0", "--speeds", "40"], "strictly increasing"),
    (["--masses", "2200", "--altitudes", "0:20000:5000", "--speeds", "40"], "11000"),
    (["--masses", "2200", "--altitudes", "0", "--speeds", "40", "--workers", "2",
      "--scheduler", "tcp://x:1"], "not allowed with"),
])
def test_cli_refuses_bad_arguments(argv, words, tmp_path, capsys):
    code = main(["envelope", *argv, "--out", str(tmp_path / "s.zarr")])
    assert code == 2 and words in capsys.readouterr().err


def test_cli_refuses_an_unwritable_store(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["envelope", "--speeds", "40", "--masses", "2200", "--altitudes", "0",
                 "--out", str(blocker / "s.zarr")])
    assert code == 2 and "cannot write" in capsys.readouterr().err


def test_local_cluster_workers_share_the_cores():
    # Each worker's mapped Jacobians use MAP_THREADS threads: connect() gives the workers
    # of a LocalCluster their share of the cores, min(2, cores // workers) and at least 1.
    with connect(workers=2) as c:
        threads = c.run(lambda: __import__("symrotor.core.numpy_call",
                                           fromlist=["MAP_THREADS"]).MAP_THREADS)
        c.cluster.close()
    assert sorted(threads.values()) == [max(1, min(2, (os.cpu_count() or 1) // 2))] * 2
