"""Warm starts: a solve started from a neighbour's result converges to the cold answer; sweeps chain
their points deterministically, whatever the number of jobs."""

import logging
from dataclasses import replace

import numpy as np
import pytest
from conftest import MESH_24

from skroll import load_scene, solve_rolling, solve_static
from skroll.rolling import iteration
from skroll.studies.chains import MAX_EXTRAPOLATION, _predicted_start, _step_ratio, chains
from skroll.studies.sweep import run_sweep

COARSE = MESH_24 + ["rolling.tolerance=1e-8"]


def scene(*extra):
    return load_scene(overrides=COARSE + list(extra))


@pytest.mark.parametrize(
    "case",
    [[], ["rubber.epsilon0=1e-4"], ["drum.radius=400"]],
    ids=["paper", "eps0_1e-4", "drum_400"],
)
def test_warm_rolling_equals_cold(case):
    neighbour = solve_rolling(scene(*case, "operation.load=10000"))
    cold = solve_rolling(scene(*case))
    warm = solve_rolling(scene(*case), start=neighbour)
    assert warm["converged"] and warm["solver"]["iterations"] <= cold["solver"]["iterations"] + 2
    for key in ("rolling_resistance_N", "rolling_resistance_drum_N", "slip_mm_per_rad"):
        assert warm["rolling"][key] == pytest.approx(cold["rolling"][key], rel=1e-6)
    assert warm["approach_mm"] == pytest.approx(cold["approach_mm"], rel=1e-6)


def test_warm_start_from_far_away_still_converges_to_the_cold_answer():
    far = solve_rolling(scene("operation.load=5750"))  # half the load
    warm, cold = solve_rolling(scene(), start=far), solve_rolling(scene())
    assert warm["rolling"]["rolling_resistance_N"] == pytest.approx(cold["rolling"]["rolling_resistance_N"], rel=1e-6)
    # landing far from its start, the warm solve hands to rk4 after its first (implicit) march, as a cold one
    assert warm["solver"]["explicit_marches"] > 0
    # started on its own answer it stays implicit
    assert solve_rolling(scene(), start=cold)["solver"]["explicit_marches"] == 0


def test_a_chain_starts_a_point_from_the_secant_through_its_last_two():
    loads = (9000, 10000, 11500)  # unequal steps: the predictor must take 1.5 times the last one
    scenes = [scene(f"operation.load={load}") for load in loads]
    solved = [(scenes[0], solve_rolling(scenes[0]))]
    solved.append((scenes[1], solve_rolling(scenes[1], start=solved[0][1])))
    predicted = _predicted_start(solved, scenes[2]).start
    cold = solve_rolling(scenes[2])
    n = cold.start.disc.n_dofs
    answer, last = cold.start.x[:n], solved[1][1].start.x[:n]
    # the converged answer at 11.5 kN judges the prediction: much nearer than the last point's state
    assert np.linalg.norm(predicted.x[:n] - answer) < 0.2 * np.linalg.norm(last - answer)
    warm = solve_rolling(scenes[2], start=predicted)
    assert warm["rolling"]["rolling_resistance_N"] == pytest.approx(cold["rolling"]["rolling_resistance_N"], rel=1e-6)


def test_the_step_ratio_needs_three_scenes_on_one_line():
    a, b = scene("operation.load=9000"), scene("operation.load=10000")
    assert _step_ratio(a, b, scene("operation.load=11500")) == pytest.approx(1.5)
    assert _step_ratio(a, b, scene("operation.load=8000")) is None  # backwards
    assert _step_ratio(a, b, scene(f"operation.load={10000 + 1000 * MAX_EXTRAPOLATION + 1}")) is None
    # two fields moved in proportion are one line; out of proportion, or a new field moved, are not
    a2, b2 = (
        scene("operation.load=9000", "operation.speed_kmh=10"),
        scene("operation.load=10000", "operation.speed_kmh=12"),
    )
    assert _step_ratio(a2, b2, scene("operation.load=11000", "operation.speed_kmh=14")) == pytest.approx(1.0)
    assert _step_ratio(a2, b2, scene("operation.load=11000", "operation.speed_kmh=15")) is None
    assert _step_ratio(a, b, scene("operation.load=11000", "operation.speed_kmh=12")) is None
    assert _step_ratio(a, b, scene("operation.load=11000", "rolling.integrator=rk4")) is None


def test_a_failing_warm_start_falls_back_to_a_cold_solve(caplog):
    good = solve_rolling(scene("operation.load=10000"))
    good.start.x[:] = 1e3  # a wrecked start: the warm iteration diverges at once
    with caplog.at_level(logging.WARNING, logger="skroll"):
        result = solve_rolling(scene(), start=good)
    assert "warm start did not converge" in caplog.text
    cold = solve_rolling(scene())
    assert result["rolling"]["rolling_resistance_N"] == pytest.approx(cold["rolling"]["rolling_resistance_N"], rel=1e-9)


def test_a_failing_warm_start_falls_back_to_a_cold_solve_when_results_are_kept(caplog, monkeypatch):
    # rolling.keep_unconverged (the curves' setting) returns a failed solve marked instead of raising;
    # the warm attempt's failure (here: one iteration allowed) must still hand over to the cold solve
    solve = iteration.outer_iteration

    def starved(model, disc, start, *args, **kwargs):
        if start is not None:
            model = replace(model, rolling=replace(model.rolling, max_iterations=1))
        return solve(model, disc, start, *args, **kwargs)

    neighbour = solve_rolling(scene("operation.load=10000"))
    monkeypatch.setattr(iteration, "outer_iteration", starved)
    with caplog.at_level(logging.WARNING, logger="skroll"):
        result = solve_rolling(scene("rolling.keep_unconverged=true"), start=neighbour)
    assert "warm start did not converge" in caplog.text
    assert result["converged"]
    cold = solve_rolling(scene())
    assert result["rolling"]["rolling_resistance_N"] == pytest.approx(cold["rolling"]["rolling_resistance_N"], rel=1e-9)


def test_warm_static_equals_cold():
    neighbour = solve_static(scene("operation.load=9000"))
    warm, cold = solve_static(scene(), start=neighbour), solve_static(scene())
    assert warm["approach_mm"] == pytest.approx(cold["approach_mm"], rel=1e-10)
    assert warm["solver"]["iterations"] <= cold["solver"]["iterations"]


def test_a_start_of_another_geometry_is_ignored():
    other = solve_static(scene("mesh.n_fine=12"))
    assert solve_static(scene(), start=other)["approach_mm"] == pytest.approx(
        solve_static(scene())["approach_mm"], rel=1e-12
    )


def test_chains_follow_neighbours_and_do_not_depend_on_jobs():
    points = [{"operation.load": v} for v in (11500, 5000, 8000, 6000, 10000, 7000)]
    scenes = [scene(f"operation.load={p['operation.load']}") for p in points]
    got = chains(points, scenes, list(range(6)), "roll", length=4)
    loads = [[points[i]["operation.load"] for i in c] for c in got]
    assert loads == [[11500, 10000, 8000, 7000], [6000, 5000]]  # a greedy path from the first point


@pytest.mark.slow
def test_sweep_results_are_the_same_whatever_jobs():
    variations = {"operation.load": [6000, 7000, 8000, 9000, 10000]}
    one = run_sweep(scene(), variations, jobs=1, progress=False)
    two = run_sweep(scene(), variations, jobs=2, progress=False)
    assert [r["status"] for r in one] == ["ok"] * 5
    np.testing.assert_array_equal([r["F_R"] for r in one], [r["F_R"] for r in two])


@pytest.mark.parametrize(
    "case",
    [
        ["contact.friction_coefficient=1"],
        ['operation.drive="slip_ratio"'],
        ["operation.slip_angle=1", "mesh.half_model=false"],
    ],
    ids=["friction", "slip_ratio", "slip_angle"],
)
def test_only_free_rolling_in_adhesion_starts_from_a_prediction(case):
    # with friction the stick/slip partition is kinked in the varied value (a prediction costs iterations);
    # a driven or steered patch in adhesion has a bistable exit (a prediction can settle on its other state)
    class Solved(dict):
        start = object()

    scenes = [scene(*case, f"operation.slip_ratio={k}" if "slip_ratio" in case[0] else f"operation.load={k}")
              for k in ((0.02, 0.04, 0.06) if "slip_ratio" in case[0] else (9000, 10000, 11000))]  # fmt: skip
    assert _step_ratio(*scenes) == pytest.approx(1.0)
    solved = [(scenes[0], Solved(converged=True)), (scenes[1], Solved(converged=True))]
    assert _predicted_start(solved, scenes[2]) is solved[1][1]


def test_a_step_in_slip_ratio_marches_implicitly_throughout():
    # in adhesion a driven patch's exit point is bistable: rk4 iterations in the warm step from free
    # rolling (κ = 0.02 on the default mesh) settled on its other state, F2 0.39 % apart
    r = solve_rolling(scene('operation.drive="slip_ratio"', "operation.slip_ratio=0.02"))
    assert r["converged"] and r["solver"]["explicit_marches"] == 0


def test_a_static_chain_starts_from_its_last_point_not_a_prediction():
    # a static solve takes only the contact set of its start: a predicted state would be dropped
    class Solved(dict):
        start = object()

    scenes = [scene(f"operation.load={load}") for load in (9000, 10000, 11000)]
    solved = [(scenes[0], Solved(converged=True)), (scenes[1], Solved(converged=True))]
    assert _predicted_start(solved, scenes[2], "static") is solved[1][1]
