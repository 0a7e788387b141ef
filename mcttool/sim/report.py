"""``report.html``: the study's summary table and figures in one self-contained page."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

COLUMNS = (("energy_kwh", "net energy [kWh]", "{:.1f}"),
           ("energy_gain_percent", "gain vs fixed 50 m [%]", "{:+.2f}"),
           ("planning_model_gain_percent", "planner-only gain [%]", "{:+.2f}"),
           ("oracle_fraction", "oracle fraction", "{:.3f}"),
           ("pump_kwh", "pumping [kWh]", "{:.1f}"),
           ("rms_tracking_error_m", "rms tracking error [m]", "{:.2f}"),
           ("max_abs_euler_deg", "max |Euler| [deg]", "{:.2f}"),
           ("constraint_violations", "constraint violations", "{:d}"),
           ("qp_failures", "QP failures", "{:d}"),
           ("wall_s", "wall [s]", "{:.0f}"))


def summary_table_text(summary: dict) -> str:
    """The summary as a plain-text table (one row per profile and planner)."""
    nan = float("nan")
    # the name columns widen for a user's part ("package.module:attr") so the figures line up
    pw = max([8] + [len(p) + 1 for p in summary["profiles"]])
    nw = max([11] + [len(n) + 1 for rows in summary["profiles"].values() for n in rows])
    lines = [f"{'profile':<{pw}}{'planner':<{nw}}{'net kWh':>10}{'gain %':>8}{'plan. %':>8}"
             f"{'oracle fr.':>11}{'rms err m':>10}{'max Euler':>10}{'viol.':>6}{'QP fail':>8}"]
    for profile, rows in summary["profiles"].items():
        for name, r in rows.items():
            if "error" in r:
                lines.append(f"{profile:<{pw}}{name:<{nw}}FAILED: {r['error']}")
                continue
            frac = r.get("oracle_fraction")
            lines.append(f"{profile:<{pw}}{name:<{nw}}{r['energy_kwh']:>10.1f}"
                         f"{r.get('energy_gain_percent', nan):>8.2f}"
                         f"{r.get('planning_model_gain_percent', nan):>8.2f}"
                         f"{(frac if frac is not None else nan):>11.2f}"
                         f"{r['rms_tracking_error_m']:>10.2f}{r['max_abs_euler_deg']:>10.2f}"
                         f"{r['constraint_violations']:>6d}{r['qp_failures']:>8d}")
    return "\n".join(lines)


def summary_table_html(summary: dict) -> str:
    """The summary as an HTML table (one row per profile and planner)."""
    head = "".join(f"<th>{html.escape(label)}</th>" for _, label, _ in COLUMNS)
    rows = []
    for profile, by_planner in summary["profiles"].items():
        for planner, row in by_planner.items():
            cells = [f"<td>{html.escape(profile)}</td>", f"<td>{html.escape(planner)}</td>"]
            if "error" in row:
                cells.append(f'<td colspan="{len(COLUMNS)}" class="err">FAILED: '
                             f"{html.escape(row['error'])}</td>")
            else:
                for key, _, fmt in COLUMNS:
                    v = row.get(key)
                    cells.append("<td>–</td>" if v is None else f"<td>{fmt.format(v)}</td>")
            rows.append("<tr>" + "".join(cells) + "</tr>")
    return (f"<table><thead><tr><th>profile</th><th>planner</th>{head}</tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table>")


def gain_notes_html(summary: dict) -> str:
    """One line per profile and planner: closed-loop gain against the planner-only gain."""
    items = []
    for profile, by_planner in summary["profiles"].items():
        for planner, row in by_planner.items():
            a, b = row.get("energy_gain_percent"), row.get("planning_model_gain_percent")
            if a is None or b is None or planner == "fixed_50m":
                continue
            items.append(f"<li>{html.escape(profile)} / {html.escape(planner)}: closed loop "
                         f"{a:+.2f} %, planner-only {b:+.2f} % ({a - b:+.2f} points)</li>")
    if not items:
        return ""
    return ("<p>Gain over fixed 50 m on the plant against the same path priced by the planning "
            "model:</p><ul>" + "".join(items) + "</ul>")


def write_report(out_dir: str | Path, summary: dict) -> Path:
    """Write ``out_dir/report.html`` with the table and every figure named in ``summary``."""
    out = Path(out_dir)
    figures = []
    for name in summary.get("figures", []):
        data = base64.b64encode((out / name).read_bytes()).decode("ascii")
        figures.append(f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,'
                       f'{data}"><figcaption>{html.escape(name)}</figcaption></figure>')
    scene = summary.get("scene")
    scene_link = (f'<p>Animated 3-D scene of the {html.escape(scene["run"])} run: '
                  f'<a href="{scene["file"]}">{scene["file"]}</a> (opens offline).</p>'
                  if scene else "")
    cfg = html.escape(json.dumps(summary.get("config", {}), indent=1, default=str))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>mcttool study report</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1200px; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
th, td {{ border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }}
th {{ background: #eee; }} td:nth-child(-n+2) {{ text-align: left; }}
td.err {{ color: #a00; text-align: left; }}
figure {{ margin: 1.5em 0; }} img {{ max-width: 100%; }}
</style></head><body>
<h1>Integrated depth planning and tracking: study report</h1>
<p>{summary.get('failed_runs', 0)} failed run(s); whole study {summary.get('wall_s', 0):.0f} s
wall. Energy is the plant's: generator torque &times; rotor speed &times; efficiency, less the
pumping the tanks did. The planner-only gain prices the same planned path with the planning
model (paper eqs. (12)&ndash;(15)).</p>
{summary_table_html(summary)}
{gain_notes_html(summary)}
{scene_link}
{''.join(figures)}
<h2>Configuration</h2><pre>{cfg}</pre>
</body></html>
"""
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
