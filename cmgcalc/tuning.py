r"""Controller tuning of the design (replaces the thesis's trial and error, §5.2.2, §6.2).

The design is the scaled one when the spec has a ``scaling`` section, else the full-scale one;
its scenarios are the spec's ``scenarios`` (or the full-scale scenario scaled by the law).

Cost (``mode: optimize``), summed over the scenarios, each of duration T:

.. math:: J = \sum_s \frac{1}{T_s^2}\int_0^{T_s} t\,\big(|\phi| + w\,|\gamma|\big)\,dt

the ITAE of the tilt plus ``gimbal_weight`` w times the ITAE of the gimbal angle (its return
to 0), in rad. A candidate that violates a constraint or does not recover scores
:math:`10^3 (1 + v)` with v the summed relative violations, so any feasible design beats every
infeasible one and the least-violating design wins when none is feasible.

``mode: match`` fits the gains so that the design's φ and γ follow the full-scale response in
scaled time, :math:`t_s = \alpha_T t` (the thesis's method for k_vs, App 11.3, here with the
low-level loop in place).

Candidates are simulated in batches — one ``solve_ivp`` for a whole population, states
ordered design by design so the Jacobian is banded — and the winner is verified by the
single-design simulator with exact event handling.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from cmgcalc import dynamics as D
from cmgcalc.results import ResultBuilder, StepResult, Value, output
from cmgcalc.scaling import law_from_spec, scaled_scenario
from cmgcalc.simulation import (Push, Scenario, controller_from, overshoot, plant_from, recovered,
                                scenario_from, settling_time, simulate)
from cmgcalc.units import si

GAINS = ("virtual_spring", "kp", "ki", "attraction")
LOG_SCALED = {"virtual_spring", "kp", "ki"}  # searched in log10
CONSTRAINTS = {  # spec key → (metric, SI unit)
    "gimbal_angle_max": ("peak_gimbal_angle", "rad"),
    "gimbal_motor_torque_max": ("peak_gimbal_motor_torque", "N*m"),
    "gimbal_rate_max": ("peak_gimbal_rate", "rad/s"),
    "cmg_torque_max": ("peak_cmg_torque", "N*m"),
    "settling_time_max": ("settling_time", "s"),
    "overshoot_max": ("overshoot", "rad"),
}
INFEASIBLE = 1e3
BATCH_RTOL, BATCH_ATOL = 1e-6, 1e-8  # the search only ranks candidates; the winner is re-run exactly


@dataclass(frozen=True)
class Batch:
    """Trajectories of n designs on one time grid: y has shape (5, n, len(t))."""

    t: np.ndarray
    y: np.ndarray
    plant: D.Plant
    ctrl: D.Controller
    stopped: np.ndarray  # the controller was switched off (singularity or fall)
    fell: np.ndarray


def _columns_for_time(obj):
    """Fields of shape (n,) → (n, 1), to broadcast over a time axis."""
    changes = {f: getattr(obj, f)[:, None] for f in obj.__dataclass_fields__
               if isinstance(getattr(obj, f), np.ndarray)}
    return replace(obj, **changes)


def simulate_batch(plant: D.Plant, ctrl: D.Controller, scenario: Scenario, n: int,
                   samples: int = 400) -> Batch:
    """Integrate n designs (fields of ``plant``/``ctrl`` broadcast to (n,)) at once.

    A design whose gimbal reaches the singularity angle or whose pendulum passes the fall
    angle is latched as stopped and frozen where it is (its derivatives set to zero): it is
    infeasible for tuning, and its free fall would only stiffen the shared integration.
    :func:`~cmgcalc.simulation.simulate` locates such events exactly.
    """
    from scipy.integrate import solve_ivp

    plant, ctrl = D.as_columns(plant, n), D.as_columns(ctrl, n)
    gate = np.ones(n)
    fell = np.zeros(n, dtype=bool)
    edges = sorted({0.0, scenario.duration, *(e for p in scenario.pushes
                                               for e in (p.start, p.start + p.duration)
                                               if 0 < e < scenario.duration)})
    # uniform samples, plus geometric ones after every discontinuity: the gimbal loop's
    # transients (J_g / k_P, a fraction of a millisecond) carry the torque peaks
    dense = [e + np.geomspace(1e-6, scenario.duration, 60) for e in edges[:-1]]
    t_grid = np.unique(np.concatenate([np.linspace(0.0, scenario.duration, samples), *dense]))
    t_grid = t_grid[t_grid <= scenario.duration]
    y = np.zeros((n, D.N_STATE))
    y[:, 0] = scenario.initial_tilt
    ts, ys = [t_grid[:1]], [y.T[:, :, None]]
    for t0, t1 in zip(edges[:-1], edges[1:]):
        load = sum(p.torque for p in scenario.pushes if p.start <= t0 + 1e-12 < p.start + p.duration)

        def rhs(t, flat, load=load):
            states = flat.reshape(n, D.N_STATE).T
            off = (np.abs(states[2]) >= scenario.singularity_angle) | (np.abs(states[0]) >= scenario.fall_angle)
            gate[off] = 0.0
            fell[np.abs(states[0]) >= scenario.fall_angle] = True
            rates = D.derivatives(t, states, plant, ctrl, load, gate)
            rates[:, gate == 0.0] = 0.0
            return rates.T.reshape(-1)

        inside = t_grid[(t_grid > t0) & (t_grid <= t1)]
        t_eval = np.unique(np.concatenate([inside, [t1]]))
        sol = solve_ivp(rhs, (t0, t1), y.reshape(-1), method="LSODA", t_eval=t_eval,
                        rtol=max(scenario.rtol, BATCH_RTOL), atol=max(scenario.atol, BATCH_ATOL), lband=D.N_STATE - 1,
                        uband=D.N_STATE - 1)
        if sol.status < 0:
            raise RuntimeError(f"batch integration failed: {sol.message}")
        states = sol.y.reshape(n, D.N_STATE, -1).transpose(1, 0, 2)
        ts.append(sol.t)
        ys.append(states)
        y = states[:, :, -1].T.copy()
    t = np.concatenate(ts)
    keep = np.concatenate([[True], np.isin(t[1:], t_grid) | (t[1:] == scenario.duration)])
    yy = np.concatenate(ys, axis=2)
    _, unique = np.unique(t[keep], return_index=True)
    return Batch(t[keep][unique], yy[:, :, keep][:, :, unique], plant, ctrl, gate == 0.0, fell)


@dataclass(frozen=True)
class Metrics:
    """Per-design figures of one scenario (arrays of shape (n,), SI)."""

    peak_gimbal_angle: np.ndarray
    peak_gimbal_rate: np.ndarray
    peak_gimbal_motor_torque: np.ndarray
    peak_cmg_torque: np.ndarray
    settling_time: np.ndarray
    overshoot: np.ndarray
    itae_tilt: np.ndarray
    itae_gimbal: np.ndarray
    recovered: np.ndarray


def batch_metrics(batch: Batch, scenario: Scenario) -> Metrics:
    plant, ctrl = _columns_for_time(batch.plant), _columns_for_time(batch.ctrl)
    u = D.controls(batch.y, plant, ctrl)
    phi, gamma = batch.y[0], batch.y[2]
    t = batch.t
    outside = np.abs(phi) > scenario.settle_band
    last = np.where(outside.any(axis=1), outside.shape[1] - 1 - np.argmax(outside[:, ::-1], axis=1), -1)
    settle = np.where(last < 0, 0.0, t[np.minimum(last + 1, t.size - 1)])
    settle = np.where(outside[:, -1], np.nan, settle)
    main = phi[np.arange(phi.shape[0]), np.argmax(np.abs(phi), axis=1)]
    over = np.maximum(0.0, np.max(-np.sign(main)[:, None] * phi, axis=1))
    upright = ~batch.fell & ~batch.stopped & ~outside[:, -1]
    return Metrics(
        peak_gimbal_angle=np.max(np.abs(gamma), axis=1),
        peak_gimbal_rate=np.max(np.abs(batch.y[3]), axis=1),
        peak_gimbal_motor_torque=np.max(np.abs(u.motor_torque), axis=1),
        peak_cmg_torque=np.max(np.abs(u.cmg_torque), axis=1),
        settling_time=settle, overshoot=over,
        itae_tilt=np.trapezoid(t * np.abs(phi), t, axis=1),
        itae_gimbal=np.trapezoid(t * np.abs(gamma), t, axis=1),
        recovered=upright)


@dataclass
class Problem:
    """What is tuned, within which bounds, against which scenarios and constraints."""

    plant: D.Plant
    ctrl: D.Controller
    names: tuple[str, ...]
    low: np.ndarray  # search space (log10 for LOG_SCALED)
    high: np.ndarray
    scenarios: list[tuple[str, Scenario]]
    limits: dict[str, float]  # metric → SI limit
    gimbal_weight: float
    mode: str = "optimize"
    reference: list | None = None  # match: per scenario (t_grid, φ_ref, γ_ref)
    simulations: int = 0

    def controller(self, x: np.ndarray) -> D.Controller:
        """Controller(s) for search points x of shape (k,) or (k, S)."""
        values = {}
        for i, name in enumerate(self.names):
            values[name] = 10 ** x[i] if name in LOG_SCALED else x[i]
        return replace(self.ctrl, **values)

    def to_search(self, name: str, value: float) -> float:
        return math.log10(value) if name in LOG_SCALED else value

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[Metrics]]:
        """(cost, violation, metrics per scenario) for points x of shape (k, S)."""
        x = np.atleast_2d(np.asarray(x, float).T).T
        n = x.shape[1]
        ctrl = self.controller(x)
        cost = np.zeros(n)
        violation = np.zeros(n)
        metrics = []
        for k, (_, scenario) in enumerate(self.scenarios):
            batch = simulate_batch(self.plant, ctrl, scenario, n)
            self.simulations += n
            m = batch_metrics(batch, scenario)
            metrics.append(m)
            if self.mode == "match":
                ref_t, ref_phi, ref_gamma = self.reference[k]
                phi_ref, gamma_ref = np.interp(batch.t, ref_t, ref_phi), np.interp(batch.t, ref_t, ref_gamma)
                scale = max(np.max(np.abs(ref_phi)), 1e-9)
                err = ((batch.y[0] - phi_ref) ** 2 + (batch.y[2] - gamma_ref) ** 2) / scale**2
                cost += np.trapezoid(err, batch.t, axis=1) / scenario.duration
                continue
            cost += (m.itae_tilt + self.gimbal_weight * m.itae_gimbal) / scenario.duration**2
            violation += np.where(m.recovered, 0.0, 1.0)
            for metric, limit in self.limits.items():
                value = np.nan_to_num(getattr(m, metric), nan=10 * limit)
                violation += np.maximum(0.0, value / limit - 1.0)
        penalized = np.where(violation > 0, INFEASIBLE * (1.0 + violation), cost)
        return penalized, violation, metrics


def compass_polish(cost, x, low, high, step=0.05, iterations=10) -> tuple[np.ndarray, float]:
    """Local polish by compass search, all 2k neighbours evaluated as one batch.

    The step (a fraction of each bound's width) halves whenever no neighbour improves.
    """
    x = np.asarray(x, float)
    width = high - low
    best = float(cost(x[:, None])[0])
    for _ in range(iterations):
        moves = np.concatenate([np.eye(x.size), -np.eye(x.size)]) * (step * width)
        trial = np.clip(x[None, :] + moves, low, high).T
        values = cost(trial)
        i = int(np.argmin(values))
        if values[i] < best:
            x, best = trial[:, i], float(values[i])
        else:
            step /= 2
    return x, best


def design_scenarios(spec, law) -> list[tuple[str, Scenario]]:
    """The design's scenarios: the spec's ``scenarios``, or its full-scale scenario scaled."""
    base = scenario_from(spec)
    if not spec.scenarios:
        name = "scenario (scaled)" if law.length != 1 else "scenario"
        return [(name, replace(scaled_scenario(base, law), name=name))]
    out = []
    for sc in spec.scenarios:
        pushes = tuple(Push(si(p["torque"], "N*m"), si(p["start"], "s"), si(p["duration"], "s"))
                       for p in sc["pushes"])
        out.append((sc["name"], replace(base, initial_tilt=si(sc["initial_tilt"], "rad"),
                                        duration=si(sc["duration"], "s"), pushes=pushes,
                                        max_step=base.max_step * law.time, name=sc["name"])))
    return out


def _bounds(spec, name, value):
    given = (spec.get("tuning.bounds") or {}).get(name)
    from cmgcalc.spec import TUNABLE_UNITS

    if given is not None:
        return tuple(si(q, TUNABLE_UNITS[name]) for q in given), "spec tuning.bounds"
    if value > 0:
        return (0.2 * value, 5.0 * value), "default: 0.2× to 5× the design value"
    return (0.0, 1.0), "default: 0 to 1 (design value 0)"


@dataclass(frozen=True)
class ScenarioOutcome:
    name: str
    before: object  # Trajectory
    after: object


@dataclass(frozen=True)
class TuneResult(StepResult):
    step = "tune"
    title = "Controller tuning of the design (§5.2.2, §6.2, App 11.3)"

    verdict: Value = output("", "", "feasible, infeasible (least-violating design), matched or not run",
                            "tuning", kind="text")
    mode: Value = output("", "", "optimize (cost) or match (full-scale response)", "tuning.mode", kind="text")
    virtual_spring: Value = output("k_vs", "N*m/rad", "design virtual spring after tuning", "tuning")
    kp: Value = output("k_P", "N*m*s/rad", "design PI gain k_P after tuning", "tuning")
    ki: Value = output("k_I", "N*m/rad", "design PI gain k_I after tuning", "tuning")
    attraction: Value = output("k_att", "1/s", "design potential-field factor after tuning", "tuning")
    cost_before: Value = output("J_0", "", "cost of the design's gains", "module docstring")
    cost_after: Value = output("J", "", "cost after tuning", "module docstring")
    recovered_before: Value = output("", "", "every scenario recovered, before", "verification run",
                                     kind="flag")
    recovered_after: Value = output("", "", "every scenario recovered, after", "verification run",
                                    kind="flag")
    peak_gimbal_angle_before: Value = output("max|γ|₀", "deg", "peak gimbal angle, before", "verification run")
    peak_gimbal_angle_after: Value = output("max|γ|", "deg", "peak gimbal angle, after", "verification run")
    peak_cmg_torque_before: Value = output("max|τ_CMG|₀", "N*m", "peak CMG torque per CMG, before",
                                           "verification run")
    peak_cmg_torque_after: Value = output("max|τ_CMG|", "N*m", "peak CMG torque per CMG, after",
                                          "verification run")
    peak_gimbal_motor_torque_before: Value = output("max|τ_GM|₀", "N*m", "peak gimbal motor torque, before",
                                                    "verification run")
    peak_gimbal_motor_torque_after: Value = output("max|τ_GM|", "N*m", "peak gimbal motor torque, after",
                                                   "verification run")
    peak_gimbal_rate_before: Value = output("max|γ̇|₀", "rad/s", "peak gimbal rate, before", "verification run")
    peak_gimbal_rate_after: Value = output("max|γ̇|", "rad/s", "peak gimbal rate, after", "verification run")
    peak_gimbal_acceleration_after: Value = output("max|γ̈|", "rad/s^2", "peak gimbal acceleration, after",
                                                   "verification run")
    settling_time_before: Value = output("t_s,0", "s", "longest settling time, before", "verification run")
    settling_time_after: Value = output("t_s", "s", "longest settling time, after", "verification run")
    overshoot_before: Value = output("φ_os,0", "deg", "largest overshoot, before", "verification run")
    overshoot_after: Value = output("φ_os", "deg", "largest overshoot, after", "verification run")
    active_constraints: Value = output("", "", "constraints within 2 % of their limit after tuning",
                                       "verification run", kind="text")
    violation: Value = output("v", "", "summed relative constraint violation after tuning",
                              "verification run")
    simulations: Value = output("n_sim", "", "designs simulated", "tuning")
    seconds: Value = output("t_cpu", "s", "wall time of the search", "tuning")
    outcomes: tuple = field(default=(), compare=False, repr=False)

    def spec_updates(self, spec) -> dict[str, str]:
        """Where the tuned gains go in a spec: scaling.overrides with scaling, else controller."""
        section = "scaling.overrides" if "scaling" in spec.given_sections else "controller"
        units = {"virtual_spring": "N*m/rad", "kp": "N*m*s/rad", "ki": "N*m/rad", "attraction": "1/s"}
        return {f"{section}.{name}": f"{self[name].to(unit):.6g} {unit}" for name, unit in units.items()}

    def parameters(self, base):
        return replace(base, virtual_spring=self.virtual_spring.to("N*m"), kp=self.kp.to("N*m*s"),
                       ki=self.ki.to("N*m"), attraction=self.attraction.to("1/s"))

    def tables(self):
        rows = []
        for o in self.outcomes:
            for label, traj in (("before", o.before), ("after", o.after)):
                s = traj.series
                rows.append([o.name, label, "yes" if recovered(traj) else "no",
                             f"{math.degrees(np.max(np.abs(s['gimbal_angle']))):.4g}",
                             f"{np.max(np.abs(s['cmg_torque'])):.4g}",
                             f"{np.max(np.abs(s['gimbal_motor_torque'])):.4g}",
                             f"{np.max(np.abs(s['gimbal_rate'])):.4g}",
                             f"{_settle(traj):.4g}", f"{math.degrees(overshoot(s['tilt'])):.3g}"])
        headers = ["scenario", "gains", "recovered", "max|γ| [deg]", "max|τ_CMG| [N·m]",
                   "max|τ_GM| [N·m]", "max|γ̇| [rad/s]", "t_s [s]", "φ_os [deg]"]
        return [("Scenarios, before and after (verification runs)", headers, rows)] if rows else []


def _settle(traj) -> float:
    return settling_time(traj.t, traj.y[0], traj.scenario.settle_band)


def exact_metrics(traj) -> dict[str, float]:
    """The constraint metrics of one exact run (SI)."""
    s = traj.series
    return {"peak_gimbal_angle": float(np.max(np.abs(s["gimbal_angle"]))),
            "peak_gimbal_motor_torque": float(np.max(np.abs(s["gimbal_motor_torque"]))),
            "peak_gimbal_rate": float(np.max(np.abs(s["gimbal_rate"]))),
            "peak_gimbal_acceleration": float(np.max(np.abs(s["gimbal_acceleration"]))),
            "peak_cmg_torque": float(np.max(np.abs(s["cmg_torque"]))),
            "settling_time": _settle(traj), "overshoot": overshoot(s["tilt"])}


def violation_of(runs, limits) -> tuple[float, list[str]]:
    """Summed relative violation of the limits over exact runs, and the active constraints."""
    total, active = 0.0, []
    for traj in runs:
        if not recovered(traj):
            total += 1.0
        m = exact_metrics(traj)
        for metric, limit in limits.items():
            value = m[metric] if not math.isnan(m[metric]) else 10 * limit
            total += max(0.0, value / limit - 1.0)
            if value >= 0.98 * limit:
                key = next(k for k, (name, _) in CONSTRAINTS.items() if name == metric)
                active.append(f"{key} ({traj.scenario.name}: {value / limit:.1%} of the limit)")
    return total, active


_progress = None


def set_progress(callback) -> None:
    """Install a callback ``callback(done, total)`` for the search's generations (or None)."""
    global _progress
    _progress = callback


def _reference(spec, base_params, law):
    """The full-scale φ(t), γ(t) against scaled time α_T t (mode match)."""
    full_scenario = scenario_from(spec)
    full = simulate(plant_from(base_params, spec), controller_from(base_params, spec),
                    replace(full_scenario, max_step=min(full_scenario.max_step, 0.005)))
    return full.t * law.time, full.y[0], full.y[2]


def run(spec, upstream) -> TuneResult:
    """The tune step: tune the design's gains (or, without a tuning section, evaluate them)."""
    from scipy.optimize import differential_evolution

    started = time.perf_counter()
    base = upstream["fullscale"].parameters()
    design = upstream["scale"].parameters(base)
    law = law_from_spec(spec, base.mass)
    plant, ctrl0 = plant_from(design, spec), controller_from(design, spec)
    tuning = "tuning" in spec.given_sections
    mode = spec.get("tuning.mode") if tuning else "optimize"
    scenarios = design_scenarios(spec, law)
    if mode == "match":
        scenarios = [("scenario (scaled)", replace(scaled_scenario(scenario_from(spec), law),
                                                   name="scenario (scaled)"))]
    names = tuple(spec.get("tuning.parameters")) if tuning else GAINS
    limits = {CONSTRAINTS[k][0]: si(q, CONSTRAINTS[k][1])
              for k, q in (spec.get("tuning.constraints") or {}).items() if q is not None}
    if not tuning:
        limits = {"peak_gimbal_angle": math.radians(60)}
    bounds, bound_notes = [], {}
    for name in names:
        (lo, hi), note = _bounds(spec, name, getattr(ctrl0, name))
        bound_notes[name] = note
        if name in LOG_SCALED:
            if lo <= 0:
                from cmgcalc.spec import Problem as SpecProblem, SpecError

                raise SpecError([SpecProblem(f"tuning.bounds.{name}", "must be positive (searched in log)")])
            lo, hi = math.log10(lo), math.log10(hi)
        bounds.append((lo, hi))
    problem = Problem(plant, ctrl0, names, np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds]),
                      scenarios, limits, spec.get("tuning.gimbal_weight"), mode=mode)
    if mode == "match":
        problem.reference = [_reference(spec, base, law)]
    x0 = np.array([np.clip(problem.to_search(n, getattr(ctrl0, n)), *b) for n, b in zip(names, bounds)])
    cost_before = float(problem.evaluate(x0[:, None])[0][0])
    best = x0
    if tuning:
        generations = spec.get("tuning.maxiter")
        done = [0]

        def tick(*_args, **_kw):
            done[0] += 1
            if _progress:
                _progress(done[0], generations)

        result = differential_evolution(
            lambda x: problem.evaluate(x)[0], bounds, vectorized=True, updating="deferred",
            seed=spec.get("tuning.seed"), maxiter=generations, popsize=spec.get("tuning.popsize"),
            polish=False, tol=1e-8, callback=tick, init="sobol")
        best = result.x
        if spec.get("tuning.polish"):
            best, _ = compass_polish(lambda x: problem.evaluate(x)[0], best, problem.low, problem.high)
        if cost_before < float(problem.evaluate(best[:, None])[0][0]):
            best = x0  # never hand back a design worse than the one given
    ctrl1 = replace(ctrl0, **{n: float(getattr(problem.controller(best), n)) for n in names})
    cost_after = float(problem.evaluate(np.asarray(best)[:, None])[0][0])
    outcomes = []
    for name, scenario in scenarios:
        before = simulate(plant, ctrl0, scenario)
        after = before if ctrl1 == ctrl0 else simulate(plant, ctrl1, scenario)
        outcomes.append(ScenarioOutcome(name, before, after))
    v_before, _ = violation_of([o.before for o in outcomes], limits)
    v_after, active = violation_of([o.after for o in outcomes], limits)

    from cmgcalc.fullscale import model_inputs
    from cmgcalc.scaling import ScaleResult

    b = ResultBuilder(TuneResult, inputs=model_inputs("scale", ScaleResult)
                      + ("environment.gravity", "scenarios", "scenario", "tuning", "scale.time_factor"))
    if not tuning:
        verdict = "not run: no tuning section, the design's gains evaluated"
    elif mode == "match":
        verdict = f"matched (residual {cost_after:.3g})"
    else:
        verdict = "feasible" if v_after == 0 else "infeasible: least-violating design"
    b.set("verdict", verdict)
    b.set("mode", mode if tuning else "none", inputs=("tuning.mode",))
    for name in GAINS:
        unit = {"virtual_spring": "N*m", "kp": "N*m*s", "ki": "N*m", "attraction": "1/s"}[name]
        before_value, after_value = getattr(ctrl0, name), getattr(ctrl1, name)
        note = ""
        if name in names and tuning:
            note = f"was {before_value:.4g} ({after_value / before_value - 1:+.0%}); " \
                   f"bounds {bound_notes[name]}" if before_value else f"bounds {bound_notes[name]}"
        b.set(name, after_value, unit, inputs=(f"scale.{name}", "tuning.parameters"), note=note,
              source="tuned" if name in names and tuning else f"scale.{name}")

    def agg(trajs, metric):
        return max(exact_metrics(t)[metric] for t in trajs)

    for label, trajs in (("before", [o.before for o in outcomes]), ("after", [o.after for o in outcomes])):
        b.set(f"recovered_{label}", all(recovered(t) for t in trajs))
        b.set(f"peak_gimbal_angle_{label}", agg(trajs, "peak_gimbal_angle"), "rad")
        b.set(f"peak_cmg_torque_{label}", agg(trajs, "peak_cmg_torque"), "N*m")
        b.set(f"peak_gimbal_motor_torque_{label}", agg(trajs, "peak_gimbal_motor_torque"), "N*m")
        b.set(f"peak_gimbal_rate_{label}", agg(trajs, "peak_gimbal_rate"), "rad/s")
        b.set(f"settling_time_{label}", agg(trajs, "settling_time"), "s")
        b.set(f"overshoot_{label}", agg(trajs, "overshoot"), "rad")
    b.set("peak_gimbal_acceleration_after", agg([o.after for o in outcomes], "peak_gimbal_acceleration"),
          "rad/s^2")
    b.set("cost_before", cost_before, "", note=f"violation {v_before:.3g}" if v_before else "")
    b.set("cost_after", cost_after, "")
    b.set("active_constraints", "; ".join(active) or "none")
    b.set("violation", v_after, "")
    b.set("simulations", problem.simulations + len(scenarios) * (1 + (ctrl1 != ctrl0)), "")
    b.set("seconds", time.perf_counter() - started, "s", inputs=("tune.simulations",))
    return b.build(outcomes=tuple(outcomes))
