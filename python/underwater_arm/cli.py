"""``uwarm``: the command line of the benchmark (docs/benchmark.md, docs/leaderboard.md).

    uwarm evaluate --policy pid|rbf-smc|rbf-smc-model|PATH.zip --suite v1/paper [--out DIR] [--episodes K]
                   [--name NAME] [--no-batch] [--no-plots] [--entry] [--leaderboard DIR] [--ray [ADDRESS]]
    uwarm benchmark [--out DIR] [--episodes K]      # P1–P3 on v1/paper, the README's main job
    uwarm leaderboard [--dir leaderboard]           # validate entries, rebuild README.md and index.html
    uwarm suites                                    # list the frozen suites
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from .benchmark import suites as _suites


def _episodes_arg(text: str) -> int:
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if k < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {k}")
    return k


def _suite_arg(text: str) -> str:
    if text not in _suites.available_suites():
        raise argparse.ArgumentTypeError(f"unknown suite {text!r}; choose from {', '.join(_suites.available_suites())}")
    return text


def _policy_arg(text: str) -> str:
    from .benchmark.loading import BUILTIN

    if text in BUILTIN:
        return text
    p = Path(text)
    if p.suffix != ".zip":
        raise argparse.ArgumentTypeError(
            f"expected one of {', '.join(BUILTIN)} or a PATH.zip of a stable-baselines3 model, got {text!r}")
    if not p.is_file():
        raise argparse.ArgumentTypeError(f"no such model file: {text}")
    return text


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="uwarm", description="underwater-arm benchmark: scored runs and the leaderboard.")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ev = sub.add_parser("evaluate", help="score one policy on one suite and write a result JSON and plot")
    ev.add_argument("--policy", required=True, type=_policy_arg, action="append",
                    help="pid, rbf-smc, rbf-smc-model, or PATH.zip (SB3 model with a PATH.json sidecar); repeatable")
    ev.add_argument("--suite", type=_suite_arg, action="append",
                    help="a frozen suite, e.g. v1/paper (default); repeatable")
    ev.add_argument("--out", type=Path, default=Path("results"), help="directory of the result files (default: results)")
    ev.add_argument("--episodes", type=_episodes_arg, help="only the first K episodes (the result says 'complete': false)")
    ev.add_argument("--name", help="name of the result (default: the policy's label)")
    ev.add_argument("--no-batch", action="store_true", help="one environment at a time even if the policy can batch")
    ev.add_argument("--no-plots", action="store_true", help="skip the PNG plot")
    ev.add_argument("--entry", action="store_true",
                    help="also add the result to the leaderboard entry leaderboard/entries/<name>.json (creating it)")
    ev.add_argument("--leaderboard", type=Path, default=Path("leaderboard"), help="leaderboard directory (default: leaderboard)")
    ev.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                    help="run on Ray: a local instance, or the cluster at ADDRESS (e.g. auto)")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")

    bm = sub.add_parser("benchmark", help="scored run of P1, P2, P3 on the paper suite, with plots")
    bm.add_argument("--out", type=Path, default=Path("results/benchmark"), help="directory (default: results/benchmark)")
    bm.add_argument("--episodes", type=_episodes_arg, help="only the first K episodes of v1/paper")
    bm.add_argument("--suite", type=_suite_arg, default="v1/paper", help="suite (default: v1/paper)")
    bm.add_argument("--quiet", action="store_true", help="no progress bar")

    lb = sub.add_parser("leaderboard", help="validate leaderboard entries and rebuild leaderboard/README.md and index.html")
    lb.add_argument("--dir", type=Path, default=Path("leaderboard"), help="leaderboard directory (default: leaderboard)")

    sub.add_parser("suites", help="list the frozen evaluation suites")
    return ap


def _summary_line(res: dict) -> str:
    a = res["aggregate"]
    return (f"{res['policy']['name']:<34} {res['suite']['key']:<14} score {res['score']:9.4f} mrad   "
            f"RMS {a['mean_rms_error']:.3e} rad   max {a['worst_max_error']:.3e} rad   "
            f"failures {a['failures']}/{a['episodes']}   {res['run']['wall_time_s']:.1f} s")


def _add_to_leaderboard(res: dict, info: dict, board: Path) -> Path:
    from .benchmark import leaderboard as LB
    from .benchmark.results import atomic_write_json, safe_name

    stem = safe_name(res["policy"]["name"])
    entry_path = board / "entries" / f"{stem}.json"
    plot = None
    if res.get("plots") and res.get("result_file"):
        src = Path(res["result_file"]).parent / res["plots"][0]
        plot = f"plots/{src.name}"
        (board / "plots").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, board / plot)
    result_file = None
    if res.get("result_file"):
        result_file = f"results/{Path(res['result_file']).name}"
        (board / "results").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(res["result_file"], board / result_file)
    if entry_path.exists():
        entry = LB.check_entry(json.loads(entry_path.read_text("utf-8")), str(entry_path))
        entry = LB.merge_result(entry, res, plot=plot, result_file=result_file)
    else:
        extra = {}
        if info.get("training_budget"):
            extra["training_budget"] = info["training_budget"]
        entry = LB.entry_from_result(res, name=res["policy"]["name"], kind=info.get("kind", "other"),
                                     spec=info["spec"], plot=plot, result_file=result_file, extra=extra)
        if info.get("algorithm"):
            entry["policy"]["algorithm"] = info["algorithm"]
    LB.check_entry(entry, str(entry_path))
    return atomic_write_json(entry_path, entry)


def cmd_evaluate(args, parser) -> int:
    from .benchmark import run_suite
    from .benchmark.loading import PolicySpecError, load_policy

    suites = args.suite or ["v1/paper"]
    if args.name and len(args.policy) > 1:
        parser.error("--name names one result: give it with a single --policy")
    results = []
    if args.ray:
        from .benchmark.distributed import run_many
        from .benchmark.loading import describe_policy

        try:
            described = [describe_policy(p) for p in args.policy]
        except PolicySpecError as exc:
            print(f"uwarm evaluate: error: {exc}", file=sys.stderr)
            return 2
        names = [args.name or d["label"] for d in described]
        results = run_many(args.policy, suites, address=None if args.ray == "local" else args.ray,
                           episodes=args.episodes, batched=False if args.no_batch else None, out=args.out,
                           names=names, plots=not args.no_plots, progress=not args.quiet, policy_infos=described)
        infos = [d for d in described for _ in suites]
    else:
        infos = []
        for spec in args.policy:
            try:
                pol, info = load_policy(spec)
            except PolicySpecError as exc:
                print(f"uwarm evaluate: error: {exc}", file=sys.stderr)
                return 2
            for key in suites:
                res = run_suite(pol, key, episodes=args.episodes, out=args.out, name=args.name or info["label"],
                                batched=False if args.no_batch else None, progress=not args.quiet,
                                plots=not args.no_plots, policy_info=info)
                results.append(res)
                infos.append(info)
    for res, info in zip(results, infos):
        print(_summary_line(res))
        print(f"  result: {res.get('result_file')}" + (f"   plot: {Path(res['result_file']).parent / res['plots'][0]}"
                                                       if res.get("plots") else ""))
        if args.entry:
            print(f"  leaderboard entry: {_add_to_leaderboard(res, info, args.leaderboard)}")
    if args.entry:
        print("rebuild the leaderboard with: uwarm leaderboard")
    return 0


def cmd_benchmark(args, parser) -> int:
    from .benchmark import run_suite
    from .benchmark.loading import PolicySpecError, load_policy

    results = []
    for spec in ("pid", "rbf-smc", "rbf-smc-model"):
        try:
            pol, info = load_policy(spec)
        except PolicySpecError as exc:
            print(f"uwarm benchmark: {exc}", file=sys.stderr)
            return 1
        print(f"== {info['label']} on {args.suite}", flush=True)
        res = run_suite(pol, args.suite, episodes=args.episodes, out=args.out, name=info["label"],
                        progress=not args.quiet, policy_info=info, keep_traces=True)
        results.append(res)
    print()
    print("Scored benchmark (lower score is better; score = 1000 · CVaR_0.2 of per-episode RMS error, mrad):")
    for res in sorted(results, key=lambda r: r["score"]):
        print("  " + _summary_line(res))
    from .benchmark.results import atomic_write_text

    ranked = sorted(results, key=lambda r: r["score"])
    md = [f"# Scored benchmark on {args.suite}", "",
          "Score = 1000 · CVaR_0.2 of the per-episode RMS tracking error (mrad), lower is better (docs/benchmark.md).", "",
          "| policy | score (mrad) | mean RMS error (rad) | worst max error (rad) | failures | plot |", "|---|---|---|---|---|---|"]
    for r in ranked:
        a = r["aggregate"]
        plot = f"![plot]({r['plots'][0]})" if r.get("plots") else ""
        md.append(f"| {r['policy']['name']} | {r['score']:.4f} | {a['mean_rms_error']:.3e} | {a['worst_max_error']:.3e} "
                  f"| {a['failures']}/{a['episodes']} | {plot} |")
    from .benchmark.plots import write_comparison

    comparison = write_comparison(args.out, results)
    md += ["", f"![P1, P2 and P3 on {args.suite}]({comparison.name})"]
    summary = atomic_write_text(args.out / "summary.md", "\n".join(md) + "\n")
    print()
    print(f"Results (JSON) and tracking-error plots (PNG) are in {args.out.resolve()}/:")
    for res in results:
        print(f"  {Path(res['result_file']).name}   {res['plots'][0] if res.get('plots') else ''}")
    print(f"  {comparison.name} (the three policies compared)")
    print(f"  {summary.name} (this table, with the plots)")
    print("Protocol and metrics: docs/benchmark.md. Add a result to the leaderboard: "
          "uwarm evaluate --policy ... --entry, then uwarm leaderboard.")
    return 0


def cmd_leaderboard(args, parser) -> int:
    from .benchmark import leaderboard as LB

    try:
        out = LB.build(args.dir)
    except LB.EntryError as exc:
        print(f"uwarm leaderboard: {exc}", file=sys.stderr)
        return 1
    except (OSError, ValueError) as exc:
        print(f"uwarm leaderboard: {exc}", file=sys.stderr)
        return 1
    for k, p in out.items():
        print(f"{k}: {p}")
    return 0


def cmd_suites(args, parser) -> int:
    for key in _suites.available_suites():
        s = _suites.load_suite(key)
        print(f"{key:<14} {len(s.episodes):3d} episodes  seeds {min(s.seeds)}..{max(s.seeds)}  {s.description}")
    print(f"reserved evaluation seeds: [{_suites.RESERVED_SEEDS[0]}, {_suites.RESERVED_SEEDS[1]}) "
          "(never use them for training or tuning)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return {"evaluate": cmd_evaluate, "benchmark": cmd_benchmark, "leaderboard": cmd_leaderboard,
            "suites": cmd_suites}[args.command](args, parser)


if __name__ == "__main__":
    sys.exit(main())
