"""The compiled stepping loop equals the numpy equations of motion to the bit.

``agas_sim_plant.stepping`` writes out, per drop, the arithmetic of
``dynamics.rk4_step`` / ``dynamics.state_derivative``, ``WindProfile._lookup`` and
``atmosphere.air_density_kg_m3``. Here a reference stepper built from those numpy
functions (the plant's loop before it was compiled) flies the same drops, controlled and
not, on a uniform and a non-uniform wind grid, and every number must agree exactly.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import math

from agas_sim_plant import stepping
from agas_sim_plant.actuators import (
    ActuatorParams,
    apply_release_command,
    response_decay,
    target_glide_body,
)
from agas_sim_plant.atmosphere import air_density_kg_m3
from agas_sim_plant.canopy import C9
from agas_sim_plant.dynamics import PointMassConstants, rk4_step, state_derivative
from agas_sim_plant.plant import Plant
from agas_sim_plant.wind import random_profiles
import numpy as np
from numpy.testing import assert_array_equal
import pytest

DEG_TO_RAD = math.pi / 180.0


def _reference_flight(canopy, wind, pos, heading0, rate, commands, actuator, dt_s, ground_msl_m,
                      period_steps):
    """Fly with the numpy functions, one RK4 step at a time; return landing, time, response."""
    n = pos.shape[0]
    constants = PointMassConstants.from_canopy(canopy)
    plant = Plant(canopy, wind, pos, heading0, rate, actuator=actuator, dt_s=dt_s,
                  ground_msl_m=ground_msl_m)  # only for its initial state
    state = plant._state.copy()
    row_base = (wind.n_levels * np.arange(n) if wind.n_drops > 1 else np.zeros(n, np.intp))
    response = np.zeros((2, n))
    released = np.zeros((n, 4), dtype=bool)
    used = np.zeros(n, dtype=np.int64)
    landed = np.zeros(n, dtype=bool)
    landing_en = np.full((n, 2), np.nan)
    landing_t = np.full(n, np.nan)
    step = 0
    for command in commands:
        flying = ~landed
        new_released, new_used = apply_release_command(released, command, used, actuator)
        released = np.where(flying[:, None], new_released, released)
        used = np.where(flying, new_used, used)
        target = target_glide_body(released, actuator).T
        active = np.any(target != 0.0, axis=0)
        decay_half = response_decay(active, 0.5 * dt_s, actuator)
        decay_full = response_decay(active, dt_s, actuator)
        controlled = bool(np.any(target[:, flying]) or np.any(response[:, flying]))
        for _ in range(period_steps):
            t0_s = step * dt_s
            glide = [(0.0, 0.0)] * 3
            response_end = response
            if controlled:
                offset = response - target
                response_end = target + offset * decay_full
                stages = [(response, t0_s), (target + offset * decay_half, t0_s + 0.5 * dt_s),
                          (response_end, t0_s + dt_s)]
                glide = []
                for body, t_s in stages:
                    heading_rad = (heading0 + rate * t_s) * DEG_TO_RAD
                    sin_h, cos_h = np.sin(heading_rad), np.cos(heading_rad)
                    glide.append((body[0] * sin_h + body[1] * cos_h,
                                  body[0] * cos_h - body[1] * sin_h))

            def derivative(y, stage, glide=glide):
                east_w, north_w = wind._lookup(y[2], row_base)
                return state_derivative(y, air_density_kg_m3(y[2] + ground_msl_m), east_w,
                                        north_w, glide[stage][0], glide[stage][1], constants)

            new_state = rk4_step(state, dt_s, derivative)
            step += 1
            hit = flying & (new_state[2] <= 0.0)
            frac = state[2] / (state[2] - new_state[2])
            at_ground = state + frac * (new_state - state)
            at_ground[2] = 0.0
            landing_en[hit] = at_ground[0:2, hit].T
            landing_t[hit] = t0_s + frac[hit] * dt_s
            landed |= hit
            state = np.where(flying & ~hit, new_state, np.where(hit, at_ground, state))
            response = np.where(flying, response_end, response)
            flying = ~landed
            if landed.all():
                return landing_en, landing_t, response, used
    raise AssertionError('reference drops did not land')


MODES = ['ahead-of-time', 'numba', 'interpreted']


def _use_mode(monkeypatch: pytest.MonkeyPatch, mode: str) -> None:
    """Run the kernel ahead-of-time built, numba-compiled at run time, or interpreted."""
    if mode == 'numba':
        monkeypatch.setattr(stepping.AHEAD_OF_TIME, 'compiled', lambda: None)
    monkeypatch.setattr(stepping, 'use_compiled', lambda n_drops: mode != 'interpreted')


def test_the_ahead_of_time_build_of_the_kernel_is_there() -> None:
    """setup.sh built the kernel of the current source (else studies start numba)."""
    assert stepping.AHEAD_OF_TIME.compiled() is not None, (
        'no ahead-of-time build of the current stepping kernel: run scripts/setup.sh')


@pytest.mark.parametrize('mode', MODES)
@pytest.mark.parametrize('uniform', [True, False], ids=['uniform-grid', 'non-uniform-grid'])
def test_compiled_plant_equals_numpy_equations(uniform: bool, mode: str,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Controlled drops with changing risers land exactly where the numpy stepper puts them.

    Every way of running the kernel: built ahead of time, compiled by numba at run time
    (a study without that build) and interpreted (one drop without it).
    """
    _use_mode(monkeypatch, mode)
    rng = np.random.default_rng(3)
    n = 6
    altitude = (np.arange(0.0, 1501.0, 50.0) if uniform
                else np.concatenate([[0.0], np.cumsum(rng.uniform(20.0, 80.0, 30))]))
    wind = random_profiles(rng, n, altitude)
    pos = np.column_stack([rng.normal(0, 50, n), rng.normal(0, 50, n),
                           rng.uniform(300.0, 600.0, n)])
    heading0 = rng.uniform(0.0, 360.0, n)
    rate = rng.normal(1.8, 1.0, n)
    actuator = ActuatorParams(enforce_budget=True, budget_inputs=7)
    commands = [rng.random((n, 4)) < 0.3 for _ in range(200)]
    dt_s, period_steps = 0.05, 20
    expected = _reference_flight(C9, wind, pos, heading0, rate, commands, actuator, dt_s, 150.0,
                                 period_steps)
    plant = Plant(C9, wind, pos, heading0, rate, actuator=actuator, dt_s=dt_s,
                  ground_msl_m=150.0)
    for command in commands:
        if plant.all_landed:
            break
        plant.step(command, period_steps * dt_s)
    state = plant.state
    assert state.landed.all()
    assert_array_equal(state.landing_enu_m, expected[0])
    assert_array_equal(state.landing_t_s, expected[1])
    assert_array_equal(state.response_body, expected[2].T)
    assert_array_equal(state.inputs_used, expected[3])


def test_interpreted_kernel_flies_the_compiled_tracks() -> None:
    """One drop's track to the ground, held command or none, is the same in every mode.

    The traced positions, the touchdown and the steps must not depend on how the kernel
    runs (built ahead of time, by numba at run time, or interpreted).
    """
    rng = np.random.default_rng(8)
    n = 3
    wind = random_profiles(rng, n, np.concatenate([[0.0], np.cumsum(rng.uniform(20.0, 80.0,
                                                                                 30))]))
    pos = np.column_stack([rng.normal(0, 50, n), rng.normal(0, 50, n),
                           rng.uniform(300.0, 600.0, n)])
    heading0 = rng.uniform(0.0, 360.0, n)
    rate = rng.normal(1.8, 1.0, n)
    command = np.array([[True, False, False, False], [False] * 4, [False, True, True, False]])
    tracks = {}
    for mode in MODES:
        plant = Plant(C9, wind, pos, heading0, rate, dt_s=0.05, ground_msl_m=150.0)
        with pytest.MonkeyPatch.context() as patch:
            _use_mode(patch, mode)
            tracks[mode] = (plant.fly_to_ground(command, chunk_steps=300), plant.state)
    interpreted_track, interpreted_state = tracks['interpreted']
    for mode in MODES[:2]:
        compiled_track, compiled_state = tracks[mode]
        for a, b in zip(compiled_track, interpreted_track):
            assert a.shape[0] > 600  # several chunks, landing inside the last
            assert_array_equal(a, b)
        assert_array_equal(compiled_state.landing_enu_m, interpreted_state.landing_enu_m)
        assert_array_equal(compiled_state.landing_t_s, interpreted_state.landing_t_s)
        assert_array_equal(compiled_state.response_body, interpreted_state.response_body)


@pytest.mark.parametrize('mode', MODES[:2])
def test_compiled_kernel_flies_the_same_drops_from_a_worker_thread(
        mode: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A study's drops land on the same bits in the main thread and in any other.

    From the main thread the drops are split over two threads (the ahead-of-time build
    releases the GIL; numba's run-time build shares them out with ``prange``), from other
    threads (a Dask worker's tasks) they run on that thread alone: neither the thread nor
    how the drops are shared out may change a number, and two threads may step plants at
    once.
    """
    _use_mode(monkeypatch, mode)
    rng = np.random.default_rng(21)
    n = 2 * stepping.SPLIT_FROM_DROPS + 1  # split unevenly
    wind = random_profiles(rng, n, np.arange(0.0, 1501.0, 50.0))
    pos = np.column_stack([rng.normal(0, 50, n), rng.normal(0, 50, n),
                           rng.uniform(300.0, 600.0, n)])
    heading0 = rng.uniform(0.0, 360.0, n)
    rate = rng.normal(1.8, 1.0, n)
    commands = [rng.random((n, 4)) < 0.3 for _ in range(60)]

    def fly() -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        plant = Plant(C9, wind, pos, heading0, rate, dt_s=0.05, ground_msl_m=150.0)
        for command in commands:
            plant.step(command, 1.0)
        track = plant.fly_to_ground(np.zeros((n, 4), dtype=bool))
        return plant.state.landing_enu_m, plant.state.landing_t_s, track

    if mode == 'ahead-of-time' and stepping._CPUS >= 2:
        assert stepping._split_drops(n)  # the main thread's calls do split
    main = fly()
    with ThreadPoolExecutor(max_workers=2) as pool:
        others = [future.result(timeout=600) for future in
                  [pool.submit(fly), pool.submit(fly)]]
    for landing_enu_m, landing_t_s, track in others:
        assert_array_equal(landing_enu_m, main[0])
        assert_array_equal(landing_t_s, main[1])
        for ours, theirs in zip(track, main[2]):
            assert_array_equal(ours, theirs)
    assert np.isfinite(main[1]).all()
    if mode == 'numba':  # both of numba's builds ran
        assert stepping._PARALLEL is not None and stepping._SERIAL is not None
