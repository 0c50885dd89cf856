"""CLI commands: ``packseq stats`` (two-proportion comparisons for the human-likeness study).

packseq stats compare 15/17 8/16 --alternative greater
"""

from __future__ import annotations

from enum import StrEnum

import typer

from packseq.cli import _validate as v
from packseq.stats import MAX_N_PER_GROUP

__all__ = ["AlternativeChoice", "compare_command", "power_command", "register", "render_comparison"]

stats_app = typer.Typer(name="stats", help="Statistics for the human-likeness study.", no_args_is_help=True)


class AlternativeChoice(StrEnum):
    """``--alternative``: the hypothesis about p1 relative to p2."""

    two_sided = "two-sided"
    greater = "greater"
    less = "less"


def _fmt_p(p: float) -> str:
    return f"{p:.2e}" if p < 1e-4 else f"{p:.4f}"


@stats_app.command("compare")
def compare_command(
    first: str = typer.Argument(..., metavar="A/N", help="Group 1: successes/trials, e.g. 15/17."),
    second: str = typer.Argument(..., metavar="B/M", help="Group 2: successes/trials, e.g. 8/16."),
    alternative: AlternativeChoice = typer.Option(
        AlternativeChoice.two_sided, "--alternative", help="H1 about p1 versus p2 (greater: p1 > p2)."
    ),
    alpha: float = typer.Option(0.05, "--alpha", help="Significance level.", callback=v.probability()),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Compare two proportions: z-test, Fisher, Boschloo, Cohen's h, power and the n for 80% power."""
    from packseq import stats
    from packseq.cli._output import console, print_json

    k1, n1 = stats.parse_proportion(first)
    k2, n2 = stats.parse_proportion(second)
    result = stats.compare(k1, n1, k2, n2, alternative=alternative.value, alpha=alpha)
    if as_json:
        print_json(result.to_dict())
        return
    console.print(render_comparison(result))


@stats_app.command("power")
def power_command(
    p1: float = typer.Argument(..., help="Expected proportion in group 1, e.g. 0.88.", callback=v.fraction()),
    p2: float = typer.Argument(..., help="Expected proportion in group 2, e.g. 0.5.", callback=v.fraction()),
    n: int | None = typer.Option(
        None, "--n", help="Also give the power with n per group.", callback=v.integer(1, MAX_N_PER_GROUP)
    ),
    target: float = typer.Option(0.8, "--power", help="Target power for the sample size.", callback=v.probability()),
    alternative: AlternativeChoice = typer.Option(
        AlternativeChoice.two_sided, "--alternative", help="H1 about p1 versus p2 (greater: p1 > p2)."
    ),
    alpha: float = typer.Option(0.05, "--alpha", help="Significance level.", callback=v.probability()),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Plan a study: Cohen's h for two expected proportions and the trials per condition needed."""
    from packseq import stats
    from packseq.cli._output import console, print_json
    from packseq.errors import InputError

    h = stats.cohens_h(p1, p2)
    try:
        needed = stats.n_per_group(h, target_power=target, alpha=alpha, alternative=alternative.value)
    except InputError as exc:
        raise InputError(f"{p1!r} vs {p2!r}: {exc}") from None
    result = {
        "p1": p1,
        "p2": p2,
        "alternative": alternative.value,
        "alpha": alpha,
        "target_power": target,
        "cohens_h": h,
        "magnitude": stats.magnitude(h),
        "n_per_group": needed,
        "n": n,
        "power_at_n": None if n is None else stats.power(h, n, n, alpha=alpha, alternative=alternative.value),
    }
    if as_json:
        print_json(result)
        return
    if needed is None:
        console.print(f"h = {h:+.3f}: no sample size reaches {target:.0%} power for H1 {alternative.value}")
    else:
        console.print(
            f"h = {h:+.3f} ({stats.magnitude(h)}): {needed} trials per condition give {target:.0%} power "
            f"(α = {alpha:g}, {alternative.value})"
        )
    if n is not None:
        console.print(f"with {n} per condition the power is {result['power_at_n']:.1%}")


def render_comparison(result: object) -> object:
    """A rich table for one :class:`packseq.stats.Comparison`."""
    from packseq.cli._output import Table
    from packseq.stats import Comparison

    assert isinstance(result, Comparison)
    relation = {"two-sided": "p1 ≠ p2", "greater": "p1 > p2", "less": "p1 < p2"}[result.alternative]
    table = Table(title=f"{result.k1}/{result.n1} vs {result.k2}/{result.n2}  (H1: {relation}, α = {result.alpha:g})")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("note")
    table.add_row("p1", f"{result.p1:.1%}", f"{result.k1} of {result.n1}")
    table.add_row("p2", f"{result.p2:.1%}", f"{result.k2} of {result.n2}")
    z_note = f"z = {result.z:.3f}" + ("; small sample: use exact tests" if result.small_sample else "")
    table.add_row("two-proportion z-test p", _fmt_p(result.z_p), z_note)
    table.add_row("Fisher's exact p", _fmt_p(result.fisher_p), "")
    verdict = "reject H0" if result.boschloo_p < result.alpha else ""
    if result.boschloo_method == "exact":
        table.add_row("Boschloo's exact p", _fmt_p(result.boschloo_p), verdict)
    else:  # too many tables for the exact test: Fisher's mid-p stands in (docs/study.md)
        note = "Fisher's mid-p: the exact test stops at 100 per group"
        table.add_row("Boschloo's p (approx.)", _fmt_p(result.boschloo_p), f"{verdict}; {note}" if verdict else note)
    table.add_row("Cohen's h", f"{result.cohens_h:+.3f}", f"|h| = {result.abs_h:.3f}, {result.magnitude}")
    table.add_row("power", f"{result.power:.1%}", f"at n = {result.n1} and {result.n2}")
    n80 = "—" if result.n_for_80_power is None else str(result.n_for_80_power)
    table.add_row("n per group for 80% power", n80, "equal groups" if result.n_for_80_power else "no size reaches it")
    return table


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.add_typer(stats_app, name="stats")
