"""``scara_paper``: chapter 2 reproduced, tables 1-4 and the measured orders of the steppers.

Prints, for every stepper, e1..e4 at t = 0, 0.25, ..., 1 s with h = 0.25 s next to our closed
form and the chapter's printed "exact", parallel-RKAM and "error" columns; then the order of
each stepper measured on the linear model (against the closed form) and on the nonlinear
2-link arm (against a fine RK4 reference), and the column-by-column comparison with the
printed tables. ``--json`` prints one JSON object instead; ``--out DIR`` also writes a
Markdown report and a convergence plot (matplotlib, an optional reporting dependency).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from scara_ros.core.chapter.linear_model import (
    CHAPTER_MODEL,
    INITIAL_ERROR,
    INITIAL_RATE,
    LITERAL_MODEL,
    PRINTED_TABLES,
    TABLE_TIMES,
    LinearModel,
    printed_closed_form,
)
from scara_ros.core.physics.dynamics import TwoLinkArm, forward_dynamics, load_chapter_arm
from scara_ros.core.physics.integrators import MEASURED_ORDER, STEPPERS, Acceleration, integrate

TABLE_STEP = 0.25  # s, the chapter's step
VARIABLES = ("e1", "e2", "e3", "e4")
AGREEMENT = 1e-5  # one unit of the printed fifth decimal
LINEAR_HORIZON = 1.0  # s, the tables' horizon
LINEAR_STEPS = tuple(2.0**-k for k in range(2, 8))  # s, from the chapter's 0.25 down
# The chapter arm from q = (0.3, -0.8) rad, q' = (1.0, -1.5) rad/s for 0.5 s: a swing in which
# no component of q' or q'' changes sign, so that the geometric means stay defined.
NONLINEAR_START = ((0.3, -0.8), (1.0, -1.5))
NONLINEAR_HORIZON = 0.5  # s
NONLINEAR_STEPS = tuple(2.0**-k for k in range(5, 11))  # s
SIGN_CHANGE_START = ((0.5, 0.3), (0.6, 0.4))  # rad, rad/s: q2' and q'' change sign on [0, 1 s]
SIGN_CHANGE_HORIZON = 1.0  # s
REFERENCE_STEP = 2.0**-14  # s, RK4 reference for the nonlinear arm


# --- numbers -------------------------------------------------------------------------------------


def linear_trajectory(method: str, model: LinearModel, h: float, horizon: float) -> np.ndarray:
    """(n+1, 4) e1..e4 at t = 0, h, ..., ``horizon`` stepped by ``method``."""
    _, y, v = integrate(
        STEPPERS[method],
        model.acceleration,
        0.0,
        INITIAL_ERROR,
        INITIAL_RATE,
        h,
        round(horizon / h),
    )
    return np.stack([y[:, 0], v[:, 0], y[:, 1], v[:, 1]], axis=-1)


def closed_form(model: LinearModel, times: Sequence[float]) -> np.ndarray:
    """(len(times), 4) e1..e4 of ``model``'s closed form."""
    solution = model.solution(np.asarray(times))
    return np.stack([solution[name] for name in VARIABLES], axis=-1)


def table(method: str) -> dict[str, list[dict[str, float]]]:
    """e1..e4 rows at the table times: closed form, ``method`` at h = 0.25 s, their error."""
    exact = closed_form(CHAPTER_MODEL, TABLE_TIMES)
    numeric = linear_trajectory(method, CHAPTER_MODEL, TABLE_STEP, TABLE_TIMES[-1])
    return {
        name: [
            {
                "t": t,
                "closed_form": float(exact[row, column]),
                "numeric": float(numeric[row, column]),
                "error": float(numeric[row, column] - exact[row, column]),
            }
            for row, t in enumerate(TABLE_TIMES)
        ]
        for column, name in enumerate(VARIABLES)
    }


def convergence_order(steps: Sequence[float], errors: Sequence[float]) -> float:
    """Least-squares slope of log(error) against log(h)."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def linear_errors(method: str) -> list[float]:
    """Max |e - closed form| over e1..e4 at LINEAR_HORIZON, for each of LINEAR_STEPS."""
    exact = closed_form(CHAPTER_MODEL, [LINEAR_HORIZON])[0]
    return [
        float(
            np.abs(linear_trajectory(method, CHAPTER_MODEL, h, LINEAR_HORIZON)[-1] - exact).max()
        )
        for h in LINEAR_STEPS
    ]


def arm_acceleration(arm: TwoLinkArm) -> Acceleration:
    """y'' of the unforced arm, for the steppers."""
    return lambda _t, q, qd: forward_dynamics(arm, q, qd, np.zeros_like(q))


@cache
def arm_reference(start: tuple[tuple[float, ...], ...], horizon: float) -> np.ndarray:
    """(4,) q, q' of the chapter arm at ``horizon`` by RK4 with REFERENCE_STEP."""
    _, y, v = integrate(
        STEPPERS["rk4"],
        arm_acceleration(load_chapter_arm()),
        0.0,
        *start,
        REFERENCE_STEP,
        round(horizon / REFERENCE_STEP),
    )
    return np.concatenate([y[-1], v[-1]])


def nonlinear_errors(
    method: str,
    start: tuple[tuple[float, ...], ...] = NONLINEAR_START,
    horizon: float = NONLINEAR_HORIZON,
) -> list[float]:
    """Max |q, q' - reference| of the chapter arm at ``horizon``, for each of NONLINEAR_STEPS."""
    f, reference = arm_acceleration(load_chapter_arm()), arm_reference(start, horizon)
    errors = []
    for h in NONLINEAR_STEPS:
        _, y, v = integrate(STEPPERS[method], f, 0.0, *start, h, round(horizon / h))
        errors.append(float(np.abs(np.concatenate([y[-1], v[-1]]) - reference).max()))
    return errors


def measured_orders() -> dict[str, dict[str, float]]:
    """Slope of each stepper on the linear model and on the nonlinear arm."""
    return {
        method: {
            "linear": convergence_order(LINEAR_STEPS, linear_errors(method)),
            "nonlinear": convergence_order(NONLINEAR_STEPS, nonlinear_errors(method)),
        }
        for method in STEPPERS
    }


def report_data() -> dict:
    """The ``--json`` object: h, the tables of every stepper, the measured orders."""
    return {
        "h": TABLE_STEP,
        "tables": {method: table(method) for method in STEPPERS},
        "orders": measured_orders(),
    }


# --- comparison with the printed tables ----------------------------------------------------------


@dataclass(frozen=True)
class Comparison:
    """One printed column against one of ours: largest |difference| and where it is."""

    what: str
    variable: str
    difference: float
    at: float

    @property
    def agrees(self) -> bool:
        return self.difference <= AGREEMENT

    def cell(self) -> str:
        verdict = "agree" if self.agrees else "DISAGREE"
        return f"{verdict}, max {self.difference:.1e} (t = {self.at:g})"


EXACT_VS_OURS = 'printed "exact" vs our closed form'
EXACT_VS_LITERAL = 'printed "exact" vs closed form of eq. 5 read literally'
RKAM_VS_OURS = "printed parallel RKAM vs our RKAM"


def _printed(variable: str, column: int) -> np.ndarray:
    return np.array([row[column] for row in PRINTED_TABLES[variable]])


def _compare(what: str, variable: str, printed: np.ndarray, ours: np.ndarray) -> Comparison:
    difference = np.abs(printed - ours)
    worst = int(np.argmax(difference))
    return Comparison(what, variable, float(difference[worst]), TABLE_TIMES[worst])


def comparisons() -> list[Comparison]:
    """Every printed column against our closed forms and numerics, per variable."""
    ours = closed_form(CHAPTER_MODEL, TABLE_TIMES)
    literal = closed_form(LITERAL_MODEL, TABLE_TIMES)
    rkam = linear_trajectory("rkam", CHAPTER_MODEL, TABLE_STEP, TABLE_TIMES[-1])
    rkam_literal = linear_trajectory("rkam", LITERAL_MODEL, TABLE_STEP, TABLE_TIMES[-1])
    eq6 = printed_closed_form(TABLE_TIMES)
    rows = []
    for column, name in enumerate(VARIABLES):
        exact, printed_rkam = _printed(name, 1), _printed(name, 2)
        rows += [
            _compare(EXACT_VS_OURS, name, exact, ours[:, column]),
            _compare(EXACT_VS_LITERAL, name, exact, literal[:, column]),
            _compare("printed eq. 6 vs our closed form", name, eq6[name], ours[:, column]),
            _compare(RKAM_VS_OURS, name, printed_rkam, rkam[:, column]),
            _compare(
                "printed parallel RKAM vs our RKAM on eq. 5 read literally",
                name,
                printed_rkam,
                rkam_literal[:, column],
            ),
        ]
    return rows


def error_conventions(variable: str) -> list[str]:
    """Which difference each printed "error" is: 'RKAM - exact', 'exact - RKAM' or neither."""
    labels = []
    for _, exact, rkam, error in PRINTED_TABLES[variable]:
        if abs(exact - rkam) <= AGREEMENT and abs(error) <= AGREEMENT:
            labels.append("0")
        elif abs(error - (rkam - exact)) <= 1.5 * AGREEMENT:
            labels.append("RKAM - exact")
        elif abs(error - (exact - rkam)) <= 1.5 * AGREEMENT:
            labels.append("exact - RKAM")
        else:
            labels.append(f"neither ({rkam - exact:+.5f})")
    return labels


# --- text output ---------------------------------------------------------------------------------


def _table_lines(method: str, rows: dict[str, list[dict[str, float]]]) -> list[str]:
    lines = []
    for name in VARIABLES:
        lines.append(f"{method}: {name}(t), h = {TABLE_STEP} s")
        lines.append(
            f"{'t':>5} {'closed form':>12} {'printed':>9} {'ours':>12} {'our error':>10}"
            f" {'pr. RKAM':>9} {'pr. error':>9}"
        )
        for row, printed in zip(rows[name], PRINTED_TABLES[name], strict=True):
            lines.append(
                f"{row['t']:5.2f} {row['closed_form']:12.8f} {printed[1]:9.5f}"
                f" {row['numeric']:12.8f} {row['error']:10.2e} {printed[2]:9.5f} {printed[3]:9.5f}"
            )
        lines.append("")
    return lines


def _order_lines(orders: dict[str, dict[str, float]]) -> list[str]:
    lines = ["measured order (slope of log error vs log h)", f"{'method':8} linear  nonlinear"]
    for method, order in orders.items():
        lines.append(f"{method:8} {order['linear']:6.2f}  {order['nonlinear']:9.2f}")
    return lines


def _comparison_lines(rows: list[Comparison]) -> list[str]:
    lines = ["comparison with the printed tables (agree: within 1e-5)"]
    for row in rows:
        lines.append(f"{row.variable}: {row.what}: {row.cell()}")
    for name in VARIABLES:
        lines.append(f'{name}: printed "error" is ' + "; ".join(error_conventions(name)))
    return lines


def text_report(data: dict, rows: list[Comparison]) -> str:
    """Tables of every stepper, the measured orders and the comparison, as plain text."""
    lines = []
    for method, tables in data["tables"].items():
        lines += _table_lines(method, tables)
    return "\n".join([*lines, *_order_lines(data["orders"]), "", *_comparison_lines(rows)])


# --- Markdown report and plot --------------------------------------------------------------------


def _markdown_tables(data: dict) -> list[str]:
    lines = []
    for name in VARIABLES:
        rkam = data["tables"]["rkam"][name]
        lines += [
            f"### {name}(t)",
            "",
            "| t (s) | closed form | printed exact | our RKAM | our RKAM error |"
            " printed RKAM | printed error |",
            "|---|---|---|---|---|---|---|",
        ]
        for row, printed in zip(rkam, PRINTED_TABLES[name], strict=True):
            lines.append(
                f"| {row['t']:.2f} | {row['closed_form']:.8f} | {printed[1]:.5f} |"
                f" {row['numeric']:.8f} | {row['error']:.2e} | {printed[2]:.5f} |"
                f" {printed[3]:.5f} |"
            )
        lines += ["", "Error (numeric - closed form) of every stepper at h = 0.25 s:", ""]
        lines += ["| t (s) | " + " | ".join(data["tables"]) + " |"]
        lines += ["|---|" + "---|" * len(data["tables"])]
        for row, t in enumerate(TABLE_TIMES):
            errors = [f"{tables[name][row]['error']:.2e}" for tables in data["tables"].values()]
            lines.append(f"| {t:.2f} | " + " | ".join(errors) + " |")
        lines.append("")
    return lines


def error_ratio(data: dict, variable: str) -> float:
    """Largest |printed RKAM error| over the largest |error| of our RKAM at h = 0.25 s."""
    ours = max(abs(row["error"]) for row in data["tables"]["rkam"][variable])
    return max(abs(row[3]) for row in PRINTED_TABLES[variable]) / ours


def _markdown_comparison(data: dict, rows: list[Comparison]) -> list[str]:
    by_what: dict[str, dict[str, Comparison]] = {}
    for row in rows:
        by_what.setdefault(row.what, {})[row.variable] = row
    lines = ["| printed column vs ours | " + " | ".join(VARIABLES) + " |"]
    lines += ["|---|" + "---|" * len(VARIABLES)]
    for what, cells in by_what.items():
        lines.append(f"| {what} | " + " | ".join(cells[n].cell() for n in VARIABLES) + " |")
    lines.append(
        '| printed "error" is | '
        + " | ".join("; ".join(error_conventions(n)) for n in VARIABLES)
        + " |"
    )
    lines.append(
        "| largest printed error / largest error of our RKAM | "
        + " | ".join(f"{error_ratio(data, n):.0f}" for n in VARIABLES)
        + " |"
    )
    return lines


def _summary(data: dict, rows: list[Comparison]) -> list[str]:
    """What the comparisons say, in two sentences built from them."""

    def agreeing(what: str) -> str:
        names = [row.variable for row in rows if row.what == what and row.agrees]
        return ", ".join(names) or "none"

    ratios = [error_ratio(data, n) for n in VARIABLES]
    return [
        f'The printed "exact" columns agree with our closed form for'
        f" {agreeing(EXACT_VS_OURS)} and with the closed form of eq. 5 read literally (damping"
        f" A11 = -0.2140, growth as exp(+0.107 t)) for {agreeing(EXACT_VS_LITERAL)}. The"
        f" printed parallel-RKAM columns agree with our RKAM at h = 0.25 s for"
        f" {agreeing(RKAM_VS_OURS)}; the printed errors are {min(ratios):.0f} to"
        f" {max(ratios):.0f} times the largest error of our RKAM.",
    ]


def _verdicts(rows: list[Comparison]) -> list[str]:
    """Plain sentences, one per printed column and variable."""
    lines = []
    for row in rows:
        verb = "agrees with" if row.agrees else "does not agree with"
        what, theirs = row.what.split(" vs ")
        lines.append(
            f"- {row.variable}: {what} {verb} {theirs} (largest difference"
            f" {row.difference:.1e} at t = {row.at:g} s)."
        )
    return lines


MARKDOWN_INTRO = """\
# Chapter 2 reproduced: parallel Runge-Kutta on the robot-arm models

Generated by `scara_paper --out`. Equations (see `scara_ros/core/chapter/linear_model.py`):
e1'' + 0.2140 e1' + 0.1730 e1 = 0.00265 * 10 and e3'' + 0.3610^2 e3' + 0.0438^2 e3 =
0.0967^2 * 1, e2 = e1', e4 = e3', e1(0) = e3(0) = -1, e2(0) = e4(0) = 0: the equations whose
solutions the printed eq. 6 is. "Closed form" is our own solution of them; "printed" columns
are the chapter's tables 1-4, as printed in the chapter.
"""


def _markdown_orders(
    orders: dict[str, dict[str, float]], sign_change: dict[str, float]
) -> list[str]:
    lines = [
        "## Measured orders",
        "",
        f"Linear model: error at t = {LINEAR_HORIZON} s against the closed form, h = 1/4 ..."
        f" 1/{round(1 / LINEAR_STEPS[-1])} s. Nonlinear 2-link arm (chapter preset, unforced):"
        f" from q = {NONLINEAR_START[0]} rad, q' = {NONLINEAR_START[1]} rad/s, error at"
        f" t = {NONLINEAR_HORIZON} s against RK4 with h = 2^-14 s, h = 1/32 ..."
        f" 1/{round(1 / NONLINEAR_STEPS[-1])} s; no component of q' or q'' changes sign there.",
        "Slope: least squares of log(error) on log(h). The chapter claims order 3.",
        "",
        "| method | linear | nonlinear | stated in integrators.py"
        " | nonlinear across sign changes |",
        "|---|---|---|---|---|",
    ]
    for method, order in orders.items():
        stated = MEASURED_ORDER[method]
        lines.append(
            f"| {method} | {order['linear']:.2f} | {order['nonlinear']:.2f} |"
            f" {stated['linear']}, {stated['nonlinear']} | {sign_change[method]:.2f} |"
        )
    lines += [
        "",
        f"Last column: from q = {SIGN_CHANGE_START[0]} rad, q' = {SIGN_CHANGE_START[1]} rad/s"
        f" to t = {SIGN_CHANGE_HORIZON} s, where q2' and both q'' change sign: the geometric"
        " means fall back to arithmetic ones there, and near a zero they are far from them.",
        "",
        "![convergence](convergence.png)",
    ]
    return lines


def markdown_report(data: dict, rows: list[Comparison], sign_change: dict[str, float]) -> str:
    """The Markdown report: tables, column-by-column comparison, verdicts, orders."""
    lines = [MARKDOWN_INTRO, "## Tables 1-4 (h = 0.25 s)", "", *_markdown_tables(data)]
    lines += [
        "## Column by column",
        "",
        *_summary(data, rows),
        "",
        *_markdown_comparison(data, rows),
        "",
        *_verdicts(rows),
        "",
    ]
    lines += _markdown_orders(data["orders"], sign_change)
    return "\n".join(lines) + "\n"


def plot_convergence(path: Path) -> None:
    """Log-log error against h of every stepper on both problems, as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    problems: list[tuple[str, Sequence[float], Callable[[str], list[float]]]] = [
        ("linear model (eq. 5), t = 1 s", LINEAR_STEPS, linear_errors),
        ("nonlinear 2-link arm, t = 0.5 s", NONLINEAR_STEPS, nonlinear_errors),
    ]
    for axis, (title, steps, errors) in zip(axes, problems, strict=True):
        for method in STEPPERS:
            axis.loglog(steps, errors(method), marker="o", label=method)
        axis.set(title=title, xlabel="h (s)", ylabel="max |error| at the final time")
        axis.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def write_report(directory: Path, data: dict, rows: list[Comparison]) -> None:
    """``report.md`` and ``convergence.png`` in ``directory`` (created if missing)."""
    directory.mkdir(parents=True, exist_ok=True)
    sign_change = {
        method: convergence_order(
            NONLINEAR_STEPS, nonlinear_errors(method, SIGN_CHANGE_START, SIGN_CHANGE_HORIZON)
        )
        for method in STEPPERS
    }
    (directory / "report.md").write_text(markdown_report(data, rows, sign_change))
    plot_convergence(directory / "convergence.png")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``scara_paper``."""
    parser = argparse.ArgumentParser(prog="scara_paper", description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", type=Path, help="write report.md and convergence.png here")
    args = parser.parse_args(argv)
    data, rows = report_data(), comparisons()
    print(json.dumps(data) if args.json else text_report(data, rows))
    if args.out is not None:
        try:
            write_report(args.out, data, rows)
        except ImportError as error:
            print(f"scara_paper: the plot of --out needs matplotlib: {error}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
