"""The human-readable reports of ``workcycle validate`` and ``workcycle regress``: the text that
the command line prints where ``--json`` is not given."""

from __future__ import annotations

import numpy as np

from workcycle.optimizer.base.names import entry_text, x_form
from workcycle.sim.analysis.regress import RegressionReport
from workcycle.sim.analysis.robustness import RobustnessReport
from workcycle.sim.validate.checks import Check, ValidationReport

__all__ = ["format_regression", "format_robustness", "format_validation"]

# The width of one joint's number in the regression table, with the two spaces before the next [characters].
_COLUMN = 11


def format_validation(r: ValidationReport, title: str = "") -> str:
    """The human-readable report of ``workcycle validate``: one line per joint, n being the length
    of ``r.torque_limit``."""
    n = len(r.torque_limit)
    mode = "open loop (feed-forward only)" if r.open_loop else "feed-forward + PD"
    plant = "nominal plant" if r.plant.nominal else "perturbed plant"
    lines = []
    if title:
        lines.append(title)
    moves = getattr(r, "moves", ())  # a cycle's (a report of one move may lack the field)
    if moves:  # a cycle: each move's x, side by side
        per = len(r.x) // len(moves)
        form = ",".join(f"m{k + 1}.{name}" for k in range(len(moves)) for name in x_form(n, per == 4 * n).split(","))
        carried = " and the part where the cycle carries it"
    else:
        form, carried = x_form(n, len(r.x) == 4 * n), ""
    cycle = (f"x = {', '.join(entry_text(v, 'g') for v in r.x)} ({form} [rad/s, s])" if r.x.size
             else "external trajectory")  # no x: validate --trajectory
    lines += [
        (f"{cycle}   t_k = {r.cycle_time:.4f} s   "
         f"step {r.settings.timestep * 1e3:g} ms (RK4)   {mode}   {plant} "
         f"(payload {r.plant.arm.payload:g} kg{carried})"),
        "joint   max tracking [rad]   peak required / limit [N·m]   peak commanded [N·m]",
    ]
    for i in range(n):
        lines.append(f"  {i + 1}   {r.max_tracking_error[i]:18.3e}   {r.peak_required_torque[i]:13.4f} / "
                     f"{r.torque_limit[i]:<8g}   {r.peak_commanded_torque[i]:18.4f}")
    lines.append(f"end-effector error at t_k: {r.final_position_error:.3e} m   saturated steps: "
                 f"{r.saturated_steps}   warnings: {', '.join(f'{k} x{v}' for k, v in r.warnings.items()) or 'none'}")
    for m in moves:
        lines.append(f"  move {m['move']}: {m['start']:.3f}-{m['end']:.3f} s, {m['payload']:g} kg: max tracking "
                     f"{float(np.max(m['max_tracking_error'])):.3e} rad, peak required "
                     f"{', '.join(f'{v:.4f}' for v in m['peak_required_torque'])} N·m, arrival "
                     f"{m['arrival_error']:.3e} m")
    lines.append(f"contacts: {r.check(Check.CONTACT).detail}")
    if r.passed:
        lines.append("verdict: passed")
    else:
        lines.append(f"verdict: FAILED (first: {r.first_failure.label})")
        lines += [f"  - {reason}" for reason in r.reasons]
    return "\n".join(lines)


def format_robustness(rb: RobustnessReport) -> str:
    """The human-readable summary of ``workcycle validate --perturb``."""
    b = rb.box
    lines = [
        (f"perturbed plants: {rb.passed} of {rb.plants} pass ({rb.vertices_passed} of {rb.vertices} vertices; "
         f"random seed {rb.seed}; payload ±{b.payload:g} kg, mass scale <= {100 * b.mass_scale.max():g} %, "
         f"damping <= {b.damping.max():g} N·m·s/rad, friction <= {b.friction.max():g} N·m, "
         f"armature <= {b.armature.max():g} kg·m²)"),
        (f"judged on the torque each plant needs, saturation, tracking <= {rb.thresholds[0]:.3g} rad and the "
         f"final position <= {rb.thresholds[1]:.3g} m"),
    ]
    if rb.first_failures:
        lines.append("fails first: " + ", ".join(f"{k} {v}" for k, v in
                                                 sorted(rb.first_failures.items(), key=lambda kv: -kv[1])))
    lines.append("  #   kind     payload [kg]   max damping   max friction   max armature   verdict")
    for i, (r, kind) in enumerate(zip(rb.reports, rb.kinds, strict=True)):
        p = r.plant
        verdict = "passed" if r.passed else f"failed: {r.first_failure.label}"
        lines.append(f"  {i + 1:<3} {kind:<6} {p.arm.payload:12.4f}   {max(p.damping):11.4f}   "
                     f"{max(p.frictionloss):12.4f}   {max(p.armature):12.5f}   {verdict}")
    return "\n".join(lines)


def format_regression(r: RegressionReport) -> str:
    """The human-readable report of ``workcycle regress``."""
    lines = [(f"analytic model against MuJoCo: x = {', '.join(entry_text(v, 'g') for v in r.x)}; "
             f"{r.samples} random states, seed {r.seed}")]
    for label, group in (("trajectory", r.trajectory), ("random states", r.random)):
        first = next(iter(group.values()))
        gap = " " * max(12 + _COLUMN * (len(first.max_abs) - 3), 3)  # the relative diffs' column
        lines.append(f"{label} ({first.samples} samples)      max |diff| per joint{gap}max rel. diff per joint")
        for c in group.values():
            abs_ = "  ".join(f"{v:9.2e}" for v in c.max_abs)
            rel = "  ".join(f"{v:9.2e}" if np.isfinite(v) else f"{'–':>9}" for v in c.max_rel)
            flag = "ok" if c.passed else f"BEYOND {c.tolerance:g}"
            lines.append(f"  {c.name:<12} [{c.unit:>5}]  {abs_}   {rel}   {flag}")
    if any(not np.all(np.isfinite(c.max_rel)) for c in [*r.trajectory.values(), *r.random.values()]):
        lines.append("(–: MuJoCo's value is within the absolute tolerance of 0 on that joint, e.g. no gravity "
                     "torque about a vertical axis, so no relative difference is given)")
    lines.append(f"max_abs_error = {r.max_abs_error:.3e} N·m (tolerance {r.tolerance:g}), "
                 f"mass matrix {r.max_mass_matrix_error:.3e} kg·m² (tolerance {r.mass_tolerance:g})")
    lines.extend(f"note: {why}" for why in r.left_out)
    lines.append("verdict: " + ("passed" if r.passed else "FAILED"))
    return "\n".join(lines)
