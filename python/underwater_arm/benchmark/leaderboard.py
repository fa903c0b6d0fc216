"""The leaderboard (docs/leaderboard.md): one JSON file per entry in
``leaderboard/entries/``, validated against ``leaderboard/schema.json`` (JSON Schema 2020-12,
shipped in this package as ``leaderboard_schema.json``); :func:`build` rewrites
``leaderboard/README.md`` (a Markdown table per suite, sorted by score) and
``leaderboard/index.html`` (the same tables and the plots, static HTML, no script).

The builder reads JSON and PNG files only: it never executes submitted code, imports a module
named by an entry, or loads a pickle or a model. Every string from an entry is escaped. A
policy gets scores only by being run locally through ``uwarm evaluate``.
"""

from __future__ import annotations

import html
import json
import re
from importlib import resources
from pathlib import Path

from ..errors import ConfigError
from .results import atomic_write_json, atomic_write_text, utc_now

ENTRY_FORMAT = "uwarm-leaderboard-entry/1"
_PLOT_RE = re.compile(r"^plots/[A-Za-z0-9_.-]+\.png$")


class EntryError(ConfigError):
    """A leaderboard entry does not match the schema (attributes ``file``, ``field``, ``value``).
    ``errors`` lists every (file, field, message) found."""

    def __init__(self, errors: list[tuple[str, str, str]]):
        self.errors = errors
        self.file, self.field, _ = errors[0]
        self.value = None
        lines = [f"{f}: field '{fld}': {msg}" for f, fld, msg in errors]
        super().__init__("invalid leaderboard entr" + ("y" if len(errors) == 1 else "ies") + ":\n  " + "\n  ".join(lines))


def schema() -> dict:
    """The entry schema (a dict)."""
    return json.loads(resources.files(__package__).joinpath("leaderboard_schema.json").read_text("utf-8"))


def _field_path(err) -> str:
    parts = [str(p) for p in err.absolute_path]
    if err.validator == "required":
        m = re.match(r"'([^']+)' is a required property", err.message)
        if m:
            parts.append(m.group(1))
    elif err.validator == "additionalProperties":
        m = re.search(r"\('([^']+)'", err.message)
        if m:
            parts.append(m.group(1))
    return "/".join(parts) or "(top level)"


def validate_entry(entry, file: str = "<entry>") -> list[tuple[str, str, str]]:
    """Every schema violation of ``entry`` as (file, field path, message); [] when valid."""
    import jsonschema

    v = jsonschema.Draft202012Validator(schema())
    errs = sorted(v.iter_errors(entry), key=lambda e: (list(map(str, e.absolute_path)), e.message))
    return [(file, _field_path(e), e.message) for e in errs]


def check_entry(entry, file: str = "<entry>") -> dict:
    """Return ``entry`` if it is valid, else raise :class:`EntryError` naming each bad field."""
    errs = validate_entry(entry, file)
    if errs:
        raise EntryError(errs)
    return entry


def load_entries(root: "str | Path") -> list[tuple[str, dict]]:
    """Read and validate every ``<root>/entries/*.json`` (sorted by file name). Raises
    :class:`EntryError` listing every bad field of every bad file."""
    root = Path(root)
    out, errors = [], []
    for p in sorted((root / "entries").glob("*.json")):
        rel = str(p.relative_to(root))
        try:
            entry = json.loads(p.read_text("utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            errors.append((rel, "(file)", f"not valid JSON: {exc}"))
            continue
        e = validate_entry(entry, rel)
        if e:
            errors.extend(e)
        else:
            out.append((rel, entry))
    if errors:
        raise EntryError(errors)
    return out


def entry_from_result(result: dict, *, name: str, kind: str, spec: str, plot: str | None = None,
                      result_file: str | None = None, extra: dict | None = None) -> dict:
    """A new entry holding one suite's result (``result`` from ``run_suite``)."""
    entry = {"format": ENTRY_FORMAT, "name": name, "policy": {"kind": kind, "spec": spec},
             "date": utc_now()[:10], "results": {}}
    entry.update(extra or {})
    return merge_result(entry, result, plot=plot, result_file=result_file)


def merge_result(entry: dict, result: dict, *, plot: str | None = None, result_file: str | None = None) -> dict:
    """``entry`` with ``result``'s suite summary put under ``entry["results"][suite key]``."""
    agg = result["aggregate"]
    r = {"score": result["score"], "rms_error": agg["mean_rms_error"], "max_error": agg["worst_max_error"],
         "cvar_rms_error": agg["cvar_rms_error"], "rms_error_per_joint": agg["mean_rms_error_per_joint"],
         "max_error_per_joint": [max(ep["max_error_per_joint"][j] for ep in result["episodes"])
                                 for j in range(len(agg["mean_max_error_per_joint"]))],
         "rms_torque": agg["mean_rms_torque"], "chattering_index": agg["mean_chattering_index"],
         "chattering_index_normalized": agg["mean_chattering_index_normalized"],
         "saturation_fraction": agg["mean_saturation_fraction"], "failures": agg["failures"],
         "episodes": agg["episodes"], "complete": bool(result["suite"]["complete"]),
         "package_version": result["run"]["package_version"], "git_commit": result["run"]["git_commit"],
         "wall_time_s": result["run"]["wall_time_s"], "machine": result["run"]["machine"],
         "date": result["run"]["started_at"][:10]}
    if plot:
        r["plot"] = plot
    if result_file:
        r["result_file"] = result_file
    out = dict(entry)
    out["results"] = dict(entry.get("results", {}), **{result["suite"]["key"]: r})
    return out


def _suite_order(key: str):
    v, n = key.split("/")
    pref = {"paper": 0, "randomized": 1, "current": 2}
    return (int(v[1:]), pref.get(n, 9), n)


def tables(entries: list[tuple[str, dict]]) -> dict[str, list[dict]]:
    """{suite key: rows sorted by score (complete results first)}; each row holds the entry's
    name, kind, spec, budget and the suite's result."""
    by_suite: dict[str, list[dict]] = {}
    for file, e in entries:
        for key, r in e["results"].items():
            by_suite.setdefault(key, []).append({"file": file, "name": e["name"], "kind": e["policy"]["kind"],
                                                 "spec": e["policy"]["spec"], "budget": e.get("training_budget"),
                                                 "result": r})
    for rows in by_suite.values():
        rows.sort(key=lambda row: (not row["result"]["complete"], row["result"]["score"], row["name"]))
    return {k: by_suite[k] for k in sorted(by_suite, key=_suite_order)}


COLUMNS = ["#", "Entry", "Kind", "Score (mrad) ↓", "RMS error (rad)", "Max error (rad)", "CVaR₀.₂ RMS (rad)",
           "RMS torque (N·m)", "Chattering (norm.)", "Saturation", "Failures", "Episodes", "Training budget"]


def _budget(b) -> str:
    if not b:
        return "—"
    return f"{b['env_steps']:,} steps, {b['wall_time_s'] / 60:.1f} min, {b['machine'].get('cpu_count')} CPU"


def _cells(i: int, row: dict) -> list[str]:
    r = row["result"]
    eps = str(r["episodes"]) + ("" if r["complete"] else " (partial)")
    return [str(i), row["name"], row["kind"], f"{r['score']:.4f}", f"{r['rms_error']:.3e}", f"{r['max_error']:.3e}",
            f"{r['cvar_rms_error']:.3e}", f"{r['rms_torque']:.1f}", f"{r.get('chattering_index_normalized', 0):.3e}",
            f"{100 * r['saturation_fraction']:.2f} %", str(r["failures"]), eps, _budget(row["budget"])]


def _suite_description(key: str) -> str:
    from .suites import available_suites, load_suite

    if key in available_suites():
        s = load_suite(key)
        return f"{s.description} Seeds {min(s.seeds)}–{max(s.seeds)}."
    return "A suite this package does not ship."


def _md_escape(s: str) -> str:
    return html.escape(s, quote=False).replace("|", "\\|").replace("\n", " ")


def render_markdown(tabs: dict[str, list[dict]], generated: str) -> str:
    lines = ["# Leaderboard", "",
             "Generated by `uwarm leaderboard` from `leaderboard/entries/*.json` (do not edit by hand). "
             "Score = 1000 · CVaR₀.₂ of the per-episode RMS tracking error (mrad), a failed episode counting "
             "as π rad; lower is better. Protocol and metrics: [docs/benchmark.md](../docs/benchmark.md); "
             "how to submit: [docs/leaderboard.md](../docs/leaderboard.md). "
             "The static page with the plots: [index.html](index.html).", ""]
    if not tabs:
        lines += ["No entries yet.", ""]
    for key, rows in tabs.items():
        lines += [f"## {key}", "", _md_escape(_suite_description(key)), "",
                  "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        for i, row in enumerate(rows, 1):
            lines.append("| " + " | ".join(_md_escape(c) for c in _cells(i, row)) + " |")
        lines.append("")
    lines += [f"_Built {generated}._", ""]
    return "\n".join(lines)


_CSS = """body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1200px;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:14px}th,td{border:1px solid #ccc;padding:4px 8px;text-align:right}
th{background:#eef}td:nth-child(2),td:nth-child(3),th:nth-child(2),th:nth-child(3){text-align:left}
figure{display:inline-block;margin:0.5em;width:380px}figure img{width:100%}figcaption{font-size:12px}"""


def render_html(tabs: dict[str, list[dict]], generated: str, root: Path) -> str:
    e = html.escape
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           "<title>underwater-arm leaderboard</title>", f"<style>{_CSS}</style></head><body>",
           "<h1>underwater-arm leaderboard</h1>",
           "<p>Score = 1000 · CVaR<sub>0.2</sub> of the per-episode RMS tracking error (mrad), a failed episode "
           "counting as π rad; lower is better. Rebuilt by <code>uwarm leaderboard</code>.</p>"]
    if not tabs:
        out.append("<p>No entries yet.</p>")
    for key, rows in tabs.items():
        sid = "suite-" + re.sub(r"[^a-z0-9]+", "-", key.lower())
        out.append(f'<h2 id="{e(sid)}">{e(key)}</h2>')
        out.append(f'<p class="suite-description">{e(_suite_description(key))}</p>')
        out.append(f'<table class="suite" data-suite="{e(key)}"><thead><tr>'
                   + "".join(f"<th>{e(c)}</th>" for c in COLUMNS) + "</tr></thead><tbody>")
        for i, row in enumerate(rows, 1):
            out.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in _cells(i, row)) + "</tr>")
        out.append("</tbody></table>")
        figs = []
        for row in rows:
            p = row["result"].get("plot")
            if p and _PLOT_RE.match(p) and (root / p).is_file():
                figs.append(f'<figure><img src="{e(p)}" alt="{e(row["name"])} on {e(key)}">'
                            f"<figcaption>{e(row['name'])}: tracking error on {e(key)}</figcaption></figure>")
        if figs:
            out.append('<div class="plots">' + "".join(figs) + "</div>")
    out.append(f"<p><small>Built {e(generated)}.</small></p></body></html>")
    return "\n".join(out) + "\n"


README_START = "<!-- leaderboard:start -->"
README_END = "<!-- leaderboard:end -->"


def splice_readme(text: str, tabs: dict[str, list[dict]], suite: str = "v1/paper") -> str | None:
    """``text`` with the part between :data:`README_START` and :data:`README_END` replaced by a
    compact table of ``suite`` (None if the markers are absent)."""
    i, j = text.find(README_START), text.find(README_END)
    if i < 0 or j < i:
        return None
    rows = tabs.get(suite, [])
    lines = [f"Suite `{suite}` (score = 1000 · CVaR₀.₂ of the per-episode RMS tracking error, mrad; lower is "
             "better; all suites in [leaderboard/README.md](leaderboard/README.md)):", "",
             "| # | Entry | Kind | Score (mrad) ↓ | RMS error (rad) | Max error (rad) | Failures |", "|---|---|---|---|---|---|---|"]
    for k, row in enumerate(rows, 1):
        c = _cells(k, row)
        lines.append("| " + " | ".join(_md_escape(x) for x in (c[0], c[1], c[2], c[3], c[4], c[5], c[10])) + " |")
    if not rows:
        lines.append("| | no entries yet | | | | | |")
    return text[:i + len(README_START)] + "\n" + "\n".join(lines) + "\n" + text[j:]


def build(root: "str | Path" = "leaderboard", readme: "str | Path | None" = None) -> dict[str, Path]:
    """Validate every entry and rewrite ``<root>/schema.json``, ``<root>/README.md`` and
    ``<root>/index.html``; if ``readme`` (default: ``<root>/../README.md``) has the markers
    ``<!-- leaderboard:start -->`` / ``<!-- leaderboard:end -->``, put the v1/paper table between
    them. Raises :class:`EntryError` (nothing is written) if an entry is bad."""
    root = Path(root)
    if not (root / "entries").is_dir():
        raise ConfigError(f"{root}/entries is not a directory: run from the repository root or pass --dir")
    entries = load_entries(root)
    tabs = tables(entries)
    generated = f"from {len(entries)} entr{'y' if len(entries) == 1 else 'ies'}"
    out = {"schema": atomic_write_json(root / "schema.json", schema()),
           "readme": atomic_write_text(root / "README.md", render_markdown(tabs, generated)),
           "html": atomic_write_text(root / "index.html", render_html(tabs, generated, root))}
    top = Path(readme) if readme is not None else root.resolve().parent / "README.md"
    if top.is_file():
        new = splice_readme(top.read_text("utf-8"), tabs)
        if new is not None:
            out["project_readme"] = atomic_write_text(top, new)
    return out
