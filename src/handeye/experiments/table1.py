"""Table 1 of the paper: 19 random views ("scheme one") against the star scheme ("scheme two",
|Pc| = 0.38 m, r = 0.06 m, N = 19), solved by Tsai, Park, Horaud and Daniilidis.

Each trial draws a new random pose set and new noise for both schemes (the star plan is fixed);
the paper's e1 and e2 (x 1e-3) and the errors of X against the truth are recorded per trial,
scheme and method. Trial k of noise model m uses ``numpy.random.default_rng([seed, m, k])``, so a
trial's result does not depend on how many trials run.

The paper does not describe its random poses nor its view pairing beyond the consecutive
motions of its equations, so the runner takes as options the random baselines
(:data:`handeye.planning.RANDOM_BASELINES`: ``"wide"``, the default, ``"narrow"``,
``"narrow-roll"``), the solvers' pairings (``"consecutive"``, the default, and ``"all"``; e1 and
e2 stay on the consecutive motions) and further star steps beside the default one. Scheme labels
in the rows: ``"random"`` (wide), ``"random-narrow"``, ``"random-narrow-roll"``, ``"scheme"``
(the default step) and ``"scheme-s<k>"``. Within a trial the schemes draw from the trial's
generator in that order (the wide baseline first, then the default star, then the others), so the
default run's rows do not change when options are added; every pairing solves the same capture.

Outputs in ``out``: ``table1.csv`` (one row per noise model, trial, scheme, pairing and method:
columns ``scheme, method, trial, e1, e2, rot_err_deg, trans_err_mm`` then ``noise, n_views,
pairs``) and ``table1.md`` (the paper's layout, medians and interquartile ranges, the paper's
numbers, the reductions the paper claims; with more than the default schemes or pairings, a
table of every scheme against the default star under every pairing, :func:`schemes_markdown`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.experiments.common import (
    METHODS,
    PAIRS,
    Progress,
    evaluate,
    fmt_med_iqr,
    make_noise,
    quartiles,
    random_plan,
    scheme_plan,
    simulate,
    write_csv,
)

__all__ = [
    "COLUMNS",
    "PAPER_TABLE1",
    "SCHEMES",
    "run_table1",
    "schemes_markdown",
    "table1_markdown",
]

SCHEMES = ("random", "scheme")
COLUMNS = (
    "scheme",
    "method",
    "trial",
    "e1",
    "e2",
    "rot_err_deg",
    "trans_err_mm",
    "noise",
    "n_views",
    "pairs",
)
#: The paper's Table 1, units 1e-3: {scheme: {method: (e1, e2)}}.
PAPER_TABLE1 = {
    "random": {
        "tsai": (4.6795, 39.4150),
        "park": (4.6793, 39.4385),
        "horaud": (4.7931, 36.8387),
        "daniilidis": (14.9278, 18.3190),
    },
    "scheme": {
        "tsai": (1.1986, 2.8277),
        "park": (1.1978, 2.8296),
        "horaud": (1.1978, 2.8296),
        "daniilidis": (1.8772, 5.0873),
    },
}
_LABEL = {"random": "scheme one (19 random views)", "scheme": "scheme two (star, N=19)"}
_NAME = {"tsai": "Tsai", "park": "Park", "horaud": "Horaud", "daniilidis": "Daniilidis"}


PlanDraw = Callable[[np.random.Generator], NDArray]


def _fixed(T: NDArray) -> PlanDraw:
    """A plan that draws nothing: the same poses in every trial."""
    return lambda rng: T


def _schemes(baselines: Sequence[str], star_steps: Sequence[int]) -> list[tuple[str, PlanDraw]]:
    """(label, plan drawn from the trial's generator) in the documented draw order."""
    from handeye.planning.baseline import RANDOM_BASELINES
    from handeye.planning.star import default_step, plan_star

    unknown = [b for b in baselines if b not in RANDOM_BASELINES]
    if unknown:
        raise InvalidArgumentError(
            f"baselines: unknown random baseline(s) {', '.join(unknown)}; choose from "
            f"{', '.join(RANDOM_BASELINES)}"
        )

    def random_draw(name: str) -> PlanDraw:
        return lambda rng: random_plan(19, rng, 0.38, name)

    star = scheme_plan(19, 0.06, 0.38)
    out: list[tuple[str, PlanDraw]] = []
    if "wide" in baselines:
        out.append(("random", random_draw("wide")))
    out.append(("scheme", _fixed(star)))
    out += [(f"random-{b}", random_draw(b)) for b in dict.fromkeys(baselines) if b != "wide"]
    for s in dict.fromkeys(star_steps):
        if s != default_step(19, 0.06, 0.38):
            out.append((f"scheme-s{int(s)}", _fixed(plan_star(19, 0.06, 0.38, int(s)))))
    return out


def run_table1(
    trials: int = 100,
    seed: int = 0,
    out: Path | None = None,
    noise: tuple[str, ...] = ("pnp", "pnp-joint"),
    progress: Progress | None = None,
    *,
    baselines: Sequence[str] = ("wide",),
    pairs: Sequence[str] = (PAIRS,),
    star_steps: Sequence[int] = (),
) -> list[dict]:
    """Run the Table 1 experiment; write ``table1.csv`` and ``table1.md`` into ``out``.

    Parameters
    ----------
    trials : int
        Trials per noise model (each: one random pose set per baseline and one noisy capture
        per scheme).
    seed : int
        Seed of every generator (module docstring).
    out : path, optional
        Output folder (created); None writes nothing.
    noise : tuple of str
        Noise models (:func:`handeye.experiments.common.make_noise`).
    progress : callable, optional
        ``progress(i, n)`` after each trial.
    baselines : sequence of str
        Random baselines (:data:`handeye.planning.RANDOM_BASELINES`), default the wide one.
    pairs : sequence of {"consecutive", "all"}
        The solvers' view pairings, each solving the same captures.
    star_steps : sequence of int
        Star steps besides the default one (steps coprime with 19, at most 9).

    Returns
    -------
    list of dict
        The CSV rows.
    """
    bad = [p for p in pairs if p not in ("consecutive", "all")]
    if bad or not pairs:
        raise InvalidArgumentError(
            f"pairs: expected 'consecutive' and/or 'all', got {', '.join(bad) or '(none)'}"
        )
    schemes = _schemes(baselines, star_steps)
    rows: list[dict] = []
    total = trials * len(noise)
    done = 0
    for m, name in enumerate(noise):
        model = make_noise(name)
        for k in range(trials):
            rng = np.random.default_rng([seed, m, k])
            for scheme, draw in schemes:
                cap = simulate(draw(rng), rng, model)
                for pairing in dict.fromkeys(pairs):
                    metrics, _, _ = evaluate(cap, METHODS, pairing)
                    for method in METHODS:
                        rows.append(
                            {
                                "scheme": scheme,
                                "method": method,
                                "trial": k,
                                **metrics[method],
                                "noise": name,
                                "n_views": cap.n_views,
                                "pairs": pairing,
                            }
                        )
            done += 1
            if progress:
                progress(done, total)
    if out is not None:
        command = f"handeye reproduce table1 --trials {trials} --seed {seed}"
        command += f" --noise {','.join(noise)}" if tuple(noise) != ("pnp", "pnp-joint") else ""
        more = len(schemes) > 2 or len(set(pairs)) > 1
        if more:
            command += f" --baselines {','.join(baselines)} --pairs {','.join(pairs)}"
            command += f" --star-steps {','.join(map(str, star_steps))}" if star_steps else ""
        _write(Path(out), rows, command, more)
    return rows


def _write(out: Path, rows: list[dict], command: str, more: bool) -> None:
    write_csv(out / "table1.csv", rows, COLUMNS)
    header = f"Command: `{command}`\n\n"
    paper_layout = any(r["scheme"] == "random" and r["pairs"] == PAIRS for r in rows)
    text = header + (table1_markdown(rows) if paper_layout else "")
    if more:
        text += "\n" + schemes_markdown(rows)
    (out / "table1.md").write_text(text)


def _sel(rows, noise, scheme, method, key, pairs=PAIRS):
    return [
        r[key]
        for r in rows
        if r["noise"] == noise
        and r["scheme"] == scheme
        and r["method"] == method
        and r.get("pairs", PAIRS) == pairs
    ]


def table1_markdown(rows: list[dict]) -> str:
    """The paper's layout for each noise model: e1, e2 (x 1e-3) and ground-truth errors,
    median [IQR], the paper's numbers, and the scheme-vs-random reductions of the medians."""
    from handeye.experiments.common import make_noise

    lines: list[str] = []
    noises = list(dict.fromkeys(r["noise"] for r in rows))
    n_trials = len({r["trial"] for r in rows})
    for noise in noises:
        lines += [
            f"### Noise model `{noise}`: {make_noise(noise).describe()}",
            "",
            f"e1, e2 in units of 1e-3 (the paper's), median [interquartile range] over "
            f"{n_trials} trials; consecutive view pairs.",
            "",
            "| scheme | " + " | ".join(f"{_NAME[m]} e1 | {_NAME[m]} e2" for m in METHODS) + " |",
            "|---|" + "---|---|" * len(METHODS),
        ]
        for scheme in SCHEMES:
            cells = []
            for m in METHODS:
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "e1"), 1e3, 3))
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "e2"), 1e3, 3))
            lines.append(f"| {_LABEL[scheme]} | " + " | ".join(cells) + " |")
        for scheme in SCHEMES:
            cells = [f"{v:.4f}" for m in METHODS for v in PAPER_TABLE1[scheme][m]]
            lines.append(f"| paper: {_LABEL[scheme]} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Error of X against the ground truth, median [interquartile range]:",
            "",
            "| scheme | "
            + " | ".join(f"{_NAME[m]} rot (deg) | {_NAME[m]} trans (mm)" for m in METHODS)
            + " |",
            "|---|" + "---|---|" * len(METHODS),
        ]
        for scheme in SCHEMES:
            cells = []
            for m in METHODS:
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "rot_err_deg"), 1, 4))
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "trans_err_mm"), 1, 3))
            lines.append(f"| {_LABEL[scheme]} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Reduction of the median, scheme two against scheme one (positive = the scheme is "
            "better; the paper: e1 +74%, e2 +92%):",
            "",
            "| method | e1 | e2 | rotation error | translation error |",
            "|---|---|---|---|---|",
        ]
        for m in METHODS:
            cells = []
            for key in ("e1", "e2", "rot_err_deg", "trans_err_mm"):
                a = quartiles(_sel(rows, noise, "random", m, key))[1]
                b = quartiles(_sel(rows, noise, "scheme", m, key))[1]
                cells.append(f"{100 * (1 - b / a):+.0f}%")
            lines.append(f"| {_NAME[m]} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


_SCHEME_LABEL = {
    "random": "random, wide (tilt <= 35 deg, any roll)",
    "random-narrow": "random, narrow (tilt <= 15 deg, no roll)",
    "random-narrow-roll": "random, narrow (tilt <= 15 deg, roll +-15 deg)",
    "scheme": "star, default step",
}


def _ratio_ci(a: Sequence[float], b: Sequence[float], n_boot: int = 2000) -> tuple[float, ...]:
    """Ratio of medians median(a) / median(b) and its 95 % percentile-bootstrap interval (the
    two samples resampled independently, a fixed generator so the table is reproducible)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rng = np.random.default_rng(0)
    mx = np.median(x[rng.integers(0, x.size, (n_boot, x.size))], axis=1)
    my = np.median(y[rng.integers(0, y.size, (n_boot, y.size))], axis=1)
    lo, hi = np.quantile(mx / my, [0.025, 0.975])
    return float(np.median(x) / np.median(y)), float(lo), float(hi)


def _verdict(lo: float, hi: float) -> str:
    if hi < 1.0:
        return "star better"
    if lo > 1.0:
        return "star worse"
    return "tie (interval contains 1)"


def schemes_markdown(rows: list[dict], method: str = "tsai") -> str:
    """Every scheme against the default star, per noise model and pairing (one method).

    Columns: e1, e2 (x 1e-3) and the errors of X (median [IQR], translation also its 90th
    percentile), the reductions of the star's medians against the row (the paper's sign:
    positive = the star is better), and the ratio star / row of the translation medians with
    its 95 % bootstrap interval and the verdict it supports.
    """
    lines: list[str] = []
    schemes = list(dict.fromkeys(r["scheme"] for r in rows))
    pairings = list(dict.fromkeys(r.get("pairs", PAIRS) for r in rows))
    for noise in dict.fromkeys(r["noise"] for r in rows):
        n_trials = len({r["trial"] for r in rows if r["noise"] == noise})
        lines += [
            f"### Every scheme against the default star: noise `{noise}`, {_NAME[method]}, "
            f"{n_trials} captures per cell",
            "",
            "| scheme | pairs | e1 (x 1e-3) | e2 (x 1e-3) | rotation (deg) | translation (mm) "
            "| translation p90 (mm) | star vs row: e1, e2, rotation, translation "
            "| translation star / row [95% CI] | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for pairing in pairings:
            star = {
                key: _sel(rows, noise, "scheme", method, key, pairing)
                for key in ("e1", "e2", "rot_err_deg", "trans_err_mm")
            }
            for scheme in schemes:
                sel = {key: _sel(rows, noise, scheme, method, key, pairing) for key in star}
                if not sel["trans_err_mm"] or not star["trans_err_mm"]:
                    continue
                red = [f"{100 * (1 - np.median(star[k]) / np.median(sel[k])):+.0f}%" for k in star]
                cells = [
                    _SCHEME_LABEL.get(scheme, scheme.replace("scheme-s", "star, step ")),
                    pairing,
                    fmt_med_iqr(sel["e1"], 1e3, 3),
                    fmt_med_iqr(sel["e2"], 1e3, 3),
                    fmt_med_iqr(sel["rot_err_deg"], 1, 4),
                    fmt_med_iqr(sel["trans_err_mm"], 1, 3),
                    f"{np.quantile(sel['trans_err_mm'], 0.9):.3f}",
                ]
                if scheme == "scheme":
                    cells += ["-", "-", "(reference)"]
                else:
                    ratio, lo, hi = _ratio_ci(star["trans_err_mm"], sel["trans_err_mm"])
                    ci = f"{ratio:.2f} [{lo:.2f}, {hi:.2f}]"
                    cells += [", ".join(red), ci, _verdict(lo, hi)]
                lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
