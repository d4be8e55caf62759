"""The fidelity tables of docs/fidelity.md, from the results folders `ipp-gym run` wrote.

    python scripts/fidelity_table.py [RESULTS] [EXPERIMENT ...]
    python scripts/fidelity_table.py --summary [RESULTS] [EXPERIMENT ...]   # one row per claim

For each experiment (default: every thesis figure) it reads ``RESULTS/<name>/report/
summary.json`` (write it with ``ipp-gym report RESULTS/<name>`` or any ``ipp-gym run``) and
prints, in Markdown, one row per agent (trials, final value mean ± std and the band std of
every plotted metric) and one row per claim (the thesis's words, the verdict, the test's p
and the figures it compared). Nothing is computed here that the report did not compute.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

THESIS = ["fig6_1", "fig6_4", "fig6_5", "fig6_9", "fig6_10", "fig6_11", "fig6_12", "fig6_13", "fig6_14",
          "fig6_15", "fig6_17", "ch7_lab", "fig6_11_detector", "detector_sensitivity", "ch2_procedural"]


def _pm(values) -> str:
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    if not x.size:
        return "–"
    return f"{x.mean():.3g} ± {x.std(ddof=1):.2g}" if x.size > 1 else f"{x.mean():.3g}"


def tables(folder: Path) -> str:
    s = json.loads((folder / "report" / "summary.json").read_text())
    exp = folder.name
    rows = s["rows"]
    metrics = sorted({k[len("final_"):] for r in rows for k in r if k.startswith("final_")})
    out = [f"**{exp}** ({s['complete']} of {s['expected']} trials complete)", ""]
    head = "| scenario | agent | trials | " + " | ".join(f"final {m} | band std {m}" for m in metrics) + " |"
    out += [head, "|" + "---|" * (3 + 2 * len(metrics))]
    for r in rows:
        cells = [r["scenario"], r["agent"], f"{r['trials']}/{r['expected']}"]
        for m in metrics:
            bs = r.get(f"band_std_{m}")
            cells += [_pm(r.get(f"final_{m}", [])), "–" if bs is None else f"{bs:.4g}"]
        out.append("| " + " | ".join(cells) + " |")
    out += ["", "| claim | verdict | p |", "|---|---|---|"]
    for c in s["claims"]:
        line = c["line"].split(" — ", 1)[-1].replace("|", "/")
        p = "–" if c.get("p") is None else f"{c['p']:.3g}"
        out.append(f"| {line} | {c['status']} | {p} |")
    facts = s.get("search_facts")
    if facts:
        out += ["", "Does the flight search? (per agent: the map ends below the prior in k of n trials; the "
                "heights its shots were taken at; the share of blind shots, at or above the detector's h_sat; "
                "people found at the end)", "",
                "| scenario | agent | prior RSE | final RSE | ends below the prior | shot height q1 / median / q3 [m] "
                "| blind shots | people found |", "|---|---|---|---|---|---|---|---|"]
        for r in facts:
            q = r.get("shot_height_quartiles_m")
            blind = r.get("blind_share")
            out.append(f"| {r['scenario']} | {r['agent']} | {r['prior_rse']:.3f} | {_pm(r['final_rse'])} | "
                       f"{r['ends_below_prior']}/{r['trials']} | "
                       f"{' / '.join(f'{v:.1f}' for v in q) if q else '–'} | "
                       f"{'–' if blind is None else f'{100 * blind:.0f} %'} | "
                       f"{_pm(r['targets_found'])} of {r['targets_total']} |")
    return "\n".join(out) + "\n"


#: the verdicts the sensitivity table reports, in its column order: (kind, subject, other, at)
SENSITIVITY_CLAIMS = [("better", "coverage_10m", "coverage_15m", "final"), ("better", "coverage_10m", "coverage_20m", "final"),
                      ("better", "coverage_15m", "coverage_20m", "final"), ("better", "ipp", "coverage_10m", "auc"),
                      ("better", "ipp", "random", "auc"), ("better", "ipp", "coverage_10m", "final"),
                      ("better", "ipp", "random", "final")]


def sensitivity(folder: Path) -> str:
    """The sensitivity table: one row per detector variant (scenario label), the final RSE of
    every agent and the verdict (with p) of each claim of Figs. 6.9 and 6.11."""
    s = json.loads((folder / "report" / "summary.json").read_text())
    agents = list(dict.fromkeys(r["agent"] for r in s["rows"]))
    scen = list(dict.fromkeys(r["scenario"] for r in s["rows"]))
    final = {(r["scenario"], r["agent"]): r.get("final_rse", []) for r in s["rows"]}
    found = {(r["scenario"], r["agent"]): r.get("final_targets_found", []) for r in s["rows"]}
    verdict = {}
    for c in s["claims"]:
        win = c.get("window")
        at = "auc" if win else "final"
        key = (c["subject"][0], c["kind"], c["subject"][1], (c.get("other") or [None, None])[1], at)
        verdict[key] = ("✓" if c["status"] == "supported" else "✗") + (
            "" if c.get("p") is None else f" {c['p']:.2g}")
    head = ["variant"] + [f"final RSE {a} (found)" for a in agents] + [
        f"{'6.9' if subj.startswith('coverage') else '6.11'}: {subj} < {other} ({at})"
        for _, subj, other, at in SENSITIVITY_CLAIMS]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for sc in scen:
        cells = [sc] + [f"{_pm(final.get((sc, a), []))} ({_pm(found.get((sc, a), []))})" for a in agents]
        cells += [verdict.get((sc, k, subj, other, at), "–") for k, subj, other, at in SENSITIVITY_CLAIMS]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def _short(c: dict) -> str:
    """A claim in a few words: kind, subject, other, metric, where."""
    subj = c["subject"][1] if c.get("subject") else "?"
    other = c["other"][1] if c.get("other") else None
    scen = c["subject"][0] if c.get("subject") else ""
    if c.get("other") and c["other"][0] != scen:  # across scenarios: name both
        subj, other, scen = "/".join(c["subject"]), "/".join(c["other"]), "across scenarios"
    win = c.get("window")
    where = f" over [{win[0]:g}, {win[1]:g}] s" if win else ""
    vs = f" vs {other}" if other else ""
    return f"{c['kind']} {subj}{vs} ({c['metric']}{where}; {scen})"


def _values(c: dict) -> str:
    v = c.get("values") or {}
    if "band_std_a" in v:
        return f"band std {v['band_std_a']:.4g} vs {v['band_std_b']:.4g}"
    if "mean_difference" in v:
        return f"mean {v['mean_a']:.4g} vs {v['mean_b']:.4g} (margin ±{v['margin']:g})"
    return ", ".join(f"{k} {x:.4g}" if isinstance(x, float) else f"{k} {x}" for k, x in v.items())


def summary(root: Path, names: list[str]) -> str:
    """One row per claim of every experiment: the fidelity table."""
    out = ["| figure | claim | thesis's words | verdict | p | figures |", "|---|---|---|---|---|---|"]
    for name in names:
        f = root / name / "report" / "summary.json"
        if not f.is_file():
            out.append(f"| {name} | not run | | | | |")
            continue
        s = json.loads(f.read_text())
        part = "" if s["complete"] == s["expected"] else f" ({s['complete']}/{s['expected']} trials)"
        for c in s["claims"]:
            line = c["line"]
            words = line.split('(thesis: "', 1)[1].split('")', 1)[0] if '(thesis: "' in line else ""
            p = "–" if c.get("p") is None else f"{c['p']:.3g}"
            out.append(f"| {name}{part} | {_short(c)} | {words} | {c['status']} | {p} | {_values(c)} |")
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    if argv and argv[0] == "--summary":
        root = Path(argv[1]) if len(argv) > 1 else Path("results")
        print(summary(root, argv[2:] or THESIS))
        return 0
    root = Path(argv[0]) if argv else Path("results")
    names = argv[1:] or THESIS
    for name in names:
        folder = root / name
        if not (folder / "report" / "summary.json").is_file():
            print(f"**{name}**: no results in {folder} (run `ipp-gym run {name}`)\n")
            continue
        print(tables(folder))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
