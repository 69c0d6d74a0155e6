"""From checkpoints to Table II: ``python -m ftnet.eval``.

    python -m ftnet.eval --variant ftnet=go1_ft --variant drparam=go1_ft_drparam:RUN --out docs/results/table2
    python -m ftnet.eval --variant ftnet=pretrained/go1_ft --out /tmp/go1_ft --quick
    python -m ftnet.eval --variant ftnet=pretrained/go1_ft,pretrained/go1_ft_s2 --with_encoder --out /tmp/seeds

Each ``--variant NAME=TASK[:RUN]`` (or ``NAME=DIR``, a directory of checkpoints) is evaluated with the protocols
of :mod:`ftnet.evaluation.protocols` (RUN: a run name or path under ``--logdir``, default the latest run of the task);
``NAME=SPEC,SPEC,...`` gives one variant several trainings (seeds) of the same task. Writes ``OUT.json``
(``{"variants": {NAME: {"FD_0.3", "FD_0.1", "SsR", "DynR", "FTL", "per_leg", "gait", "seeds", "spread", ...}},
"protocol": {...}}``, rates in percent; ``per_leg``: SsR, DynR and FTL by the leg whose calf failed; ``gait``: the
healthy gait at 0.35 m/s, ``{"duty": {FR, FL, RR, RL}, "load_n": {...}, "feet_in_use", "yaw_rate", ...}``). A
variant's figures are the means over its seeds (:func:`ftnet.evaluation.protocols.over_seeds`), each rate with the 95 %
interval of the pooled trials; ``seeds`` lists each seed's row (``seed``, ``checkpoint``, its figures and, with
``--with_encoder``, ``encoder``: SsR / DynR / FTL with the privileged latent E_theta(mu)), ``spread`` the min and
max over the seeds. And ``OUT.md``. Given variants of both kinds, the Markdown holds two tables, as the paper reports
them: Table II (the policy inputs compared under FT-Net's reward: every variant whose task uses the "ftnet"
heuristic terms) and the heuristic benchmark of Sec. IV-E (the heuristic terms compared with FT-Net's E_theta /
E_phi policy: every variant whose task trains that architecture), go1_ft in both; see :func:`table_groups`.
``--quick`` shrinks every protocol (few trials, short horizons) for smoke tests.
"""

from __future__ import annotations

import argparse
import dataclasses
from datetime import date
from pathlib import Path

from ftnet import cli
from ftnet.evaluation.protocols import (EvalCfg, evaluate, evaluate_blocks, over_seeds, recovery_rates,
                                       terrain_success)

QUICK = dict(fd_trials_per_leg=1, fd_timeout_s=1.0, ssr_trials=4, dyn_trials=4, onset_s=0.2, recovery_s=0.2,
             hold_s=0.2, walk_s=0.4, gait_worlds=2, gait_steps=20)


def parse_variant(text: str) -> tuple[str, list[tuple[str | None, str | None]]]:
    """``NAME=SPEC[,SPEC...]`` -> (NAME, [(TASK, RUN), ...]), one pair per training (seed) of the variant. A SPEC is
    ``TASK[:RUN]`` or a directory (e.g. pretrained/go1_ft), which gives (None, DIR): the task is then the one the
    checkpoint was trained on."""
    if "=" not in text:
        cli.fail(f"--variant must be NAME=TASK[:RUN] or NAME=DIR (comma-separated for several seeds), got {text!r}")
    name, rest = text.split("=", 1)
    specs = []
    for spec in rest.split(","):
        if ":" not in spec and Path(spec).is_dir():
            specs.append((None, spec))
        elif ":" not in spec and cli.looks_like_path(spec):
            cli.fail_missing_path(spec)
        else:
            task, _, run = spec.partition(":")
            specs.append((task, run or None))
    return name, specs


def add_variant_args(p: argparse.ArgumentParser, required: bool) -> None:
    """``--variant`` (repeatable, several seeds comma-separated), ``--logdir``, ``--checkpoint``, ``--device``: the
    policies a command evaluates (this module and :mod:`ftnet.evaluation.fault_zoo`; :func:`resolve_variants` reads them)."""
    p.add_argument("--variant", action="append", required=required, default=None if required else [],
                   metavar="NAME=TASK[:RUN]|NAME=DIR",
                   help="a policy to evaluate: a task and its run under --logdir (default the latest), or a "
                        "directory of checkpoints such as pretrained/go1_ft (the task read from the checkpoint); "
                        "NAME=A,B: the trainings (seeds) of one variant")
    p.add_argument("--logdir", default="logs")
    p.add_argument("--checkpoint", type=int, default=-1)
    p.add_argument("--device", default=None)


def resolve_variants(texts: list[str], logdir: str, checkpoint: int) -> list[tuple[str, object, list]]:
    """Each ``--variant`` as (NAME, task, [checkpoint of each seed]), all checked before anything long runs."""
    resolved = []
    for name, specs in (parse_variant(v) for v in texts):
        seeds = [cli.task_and_checkpoint(task_name, run, logdir, checkpoint) for task_name, run in specs]
        if len({task.name for task, _ in seeds}) > 1:
            cli.fail(f"--variant {name}: its trainings are of different tasks ({[t.name for t, _ in seeds]})")
        resolved.append((name, seeds[0][0], [ckpt for _, ckpt in seeds]))
    return resolved


def policy_factory(task, ckpt, device: str, latent: str, verbose: bool = False):
    """``factory(env)``: the policy of checkpoint ``ckpt`` acting in ``env`` (``latent``: "adaptor" E_phi or
    "encoder" E_theta(mu) for FT-Net policies); a checkpoint that does not fit exits 2."""
    from ftnet.learning.runner import CheckpointError, load_policy

    def factory(env):
        try:
            return load_policy(env, task, ckpt, device, latent, verbose=verbose)[1]
        except CheckpointError as e:
            cli.fail(str(e))
    return factory


HEURISTIC_BENCHMARK_TITLE = "Heuristic benchmark (Sec. IV-E)"


def policy_architecture(task) -> str:
    """What the actor reads, in Table II's names: "ftnet" (E_theta, and E_phi regressed concurrently with PPO),
    "encnetparam" (E_theta, E_phi only after PPO: two-phase RMA), "netparam" (mu itself beside o_t) or "drparam"
    (o_t only)."""
    train = task.train
    if train.adaptor is not None:
        return "ftnet" if train.adaptor.schedule == "concurrent" else "encnetparam"
    return "netparam" if "privileged" in train.actor_obs_groups else "drparam"


def table_groups(tasks: dict[str, object], title: str) -> list[tuple[str, list[str]]]:
    """The tables to print, each (title, variant names). The heuristic benchmark holds the variants that train
    FT-Net's architecture; it is a table of its own when it compares at least two heuristic variants. The first
    table holds the rest and, of the benchmark's rows, those with FT-Net's own heuristic terms; with none of
    those (e.g. only gcpo and acdr) there is no first table."""
    names = list(tasks)
    bench = [n for n in names if policy_architecture(tasks[n]) == "ftnet"]
    if len({tasks[n].env.rewards.heuristics for n in bench}) < 2:
        return [(title, names)]
    main = [n for n in names if n not in bench or tasks[n].env.rewards.heuristics in ("ftnet", "ftnet_paper")]
    return ([(title, main)] if main else []) + [(HEURISTIC_BENCHMARK_TITLE, bench)]


def terrain_table(results: dict[str, dict]) -> str:
    """Fig. 8 as a table: DynR / FTL per terrain and variant."""
    kinds = sorted({k for r in results.values() for k in r.get("terrains", {})})
    if not kinds:
        return ""
    rows = ["| variant | " + " | ".join(f"{k} DynR / FTL [%]" for k in kinds) + " |", f"|{'---|' * (len(kinds) + 1)}"]
    for name, r in results.items():
        t = r.get("terrains", {})
        rows.append(f"| {name} | " + " | ".join(
            f"{_rate(t[k], 'DynR')} / {_rate(t[k], 'FTL')}" if k in t else "-" for k in kinds) + " |")
    return "\n### Fig. 8: complete calf failure while walking on evaluation terrains\n\n" + "\n".join(rows) + "\n"


def markdown_table(results: dict[str, dict], title: str, note: bool = True) -> str:
    head = ["variant", "FD alpha=0.3 [m]", "FD alpha=0.1 [m]", "SsR [%]", "DynR [%]", "FTL [%]",
            "healthy: feet in use, duty FR / FL / RR / RL", "healthy: airborne / in phase / diagonal, natural"]
    after = any("after_failure" in r for r in results.values())
    head += ["after a complete failure: on three feet [%] (failed foot's duty, load share)"] if after else []
    encoder = any("encoder" in r for r in results.values())
    head += ["E_theta(mu): SsR / DynR / FTL [%]"] if encoder else []
    rows = [f"| {' | '.join(head)} |", f"|{'---|' * len(head)}"]
    for name, r in results.items():
        n = len(r.get("seeds", [None]))
        label = f"{name} ({n} seeds)" if n > 1 else name
        cells = [label, _fd(r, "FD_0.3"), _fd(r, "FD_0.1"), *(_rate(r, k) for k in ("SsR", "DynR", "FTL")), _gait(r),
                 _pattern(r)]
        if after:
            cells.append(_three_feet(r))
        if encoder:
            e = r.get("encoder")
            cells.append(" / ".join(f"{e[k]:.1f}" for k in ("SsR", "DynR", "FTL")) if e else "-")
        rows.append(f"| {' | '.join(cells)} |")
    text = ("\nRates: success % over the trials, with the 95 % Wilson interval in brackets "
            "(`ftnet.evaluation.protocols.wilson_interval`); a row of several seeds gives their mean, the interval of their "
            "pooled trials and, after it, the lowest and highest seed.\n") if note else ""
    return f"### {title}\n\n" + "\n".join(rows) + "\n" + text + terrain_table(results)


def _spread(r: dict, key: str, fmt: str) -> str:
    """`` (lo-hi)`` over a several-seed row's seeds, else nothing."""
    lo_hi = r.get("spread", {}).get(key)
    return f" ({lo_hi[0]:{fmt}}-{lo_hi[1]:{fmt}})" if lo_hi and len(r.get("seeds", [])) > 1 else ""


def _fd(r: dict, key: str) -> str:
    return f"{r[key]:.3f}" + _spread(r, key, ".2f")


def _gait(r: dict) -> str:
    """``4: 0.52 / 0.55 / 0.49 / 0.51``: feet in use and the duty factors of the healthy gait; over several seeds
    ``3, 4: min 0.40 / ...``: each seed's feet in use and each foot's lowest duty factor."""
    g = r.get("gait")
    if not g:
        return "-"
    if len(g.get("feet_in_use_per_seed", [])) > 1:
        return (", ".join(str(f) for f in g["feet_in_use_per_seed"]) + ": min "
                + " / ".join(f"{v:.2f}" for v in g["duty_min"].values()))
    return f"{g['feet_in_use']}: " + " / ".join(f"{v:.2f}" for v in g["duty"].values())


def _pattern(r: dict) -> str:
    """``0.00 / 0.05 / 0.68, yes``: the healthy gait's airborne, in-phase and diagonal-pair shares and whether it is
    natural (:func:`ftnet.envs.gait.is_natural`; over several seeds, every seed); ``no (a seed does not walk)`` where
    a seed's robot stands or sits instead (``walks``); ``-`` for a result without them."""
    g = r.get("gait") or {}
    if "airborne_share" not in g:
        return "-"
    shares = " / ".join(f"{g[f'{k}_share']:.2f}" for k in ("airborne", "in_phase", "diagonal"))
    verdict = "yes" if g["natural"] else "no" if g.get("walks", True) else "no (a seed does not walk)"
    return f"{shares}, {verdict}"


def _three_feet(r: dict) -> str:
    """``93.8 (0.03, 0.01)``: the share of the recovered walking trials on three feet after the failure, the failed
    foot's mean duty factor and its share of the load (:func:`ftnet.evaluation.protocols.gait_after_failure`;
    over seeds, pooled)."""
    a = r.get("after_failure")
    if not a or a["three_feet"] is None:
        return "-"
    load = f", {a['failed_foot_load']:.2f}" if a.get("failed_foot_load") is not None else ""
    return f"{a['three_feet']:.1f} ({a['failed_foot_duty']:.2f}{load})"


def _rate(r: dict, key: str) -> str:
    """``73.4 [61.5, 82.7]``: a rate with its 95 % interval where the result has one."""
    ci = r.get(f"{key}_ci95")
    return (f"{r[key]:.1f} [{ci[0]:.1f}, {ci[1]:.1f}]" if ci else f"{r[key]:.1f}") + _spread(r, key, ".1f")


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_variant_args(p, required=True)
    p.add_argument("--latent", choices=("adaptor", "encoder"), default="adaptor")
    p.add_argument("--with_encoder", action="store_true",
                   help="for variants with an adaptor, also SsR / DynR / FTL with the privileged latent E_theta(mu) "
                        "(each seed's 'encoder'), beside the --latent figures")
    p.add_argument("--out", required=True, help="output path without extension (.json and .md are written)")
    p.add_argument("--title", default="Table II (simulation)")
    p.add_argument("--quick", action="store_true", help="tiny protocols, for smoke tests only")
    p.add_argument("--trials", type=int, default=None, metavar="N",
                   help="SsR, DynR and FTL over N trials each (default 64, a multiple of 4: the legs take turns) "
                        "and FD over N / 16 per leg (at least 1): a quick look takes --trials 8")
    p.add_argument("--verbose", action="store_true", help="print rsl-rl's model summary for each policy")
    p.add_argument("--terrains", nargs="*", default=None, metavar="KIND",
                   help="also Fig. 8: DynR / FTL on these terrains (default none; e.g. slope cobble steps)")
    p.add_argument("--heading_gain", type=float, default=0.0,
                   help="FD only: hold the heading along world x with this yaw-rate gain (default 0: yaw rate 0, "
                        "the paper's protocol); a diagnostic")
    p.add_argument("--onset_spread_s", type=float, default=0.0,
                   help="recovery trials: spread each leg's failure onsets evenly over this many seconds after "
                        "onset_s, to meet the gait at different phases (default 0: all at onset_s)")
    args = p.parse_args(argv)
    device = cli.resolve_device(args.device)
    cli.setup_torch(device)
    options = dict(heading_gain=args.heading_gain, onset_spread_s=args.onset_spread_s)
    if args.trials is not None:
        if args.trials < 4 or args.trials % 4:
            cli.fail(f"--trials must be a positive multiple of 4 (one trial per leg in turn), got {args.trials}")
        options.update(ssr_trials=args.trials, dyn_trials=args.trials, fd_trials_per_leg=max(1, args.trials // 16))
    cfg = EvalCfg(**{**QUICK, **options}) if args.quick else EvalCfg(**options)
    resolved = resolve_variants(args.variant, args.logdir, args.checkpoint)

    def factory_for(task, ckpt, latent):
        return policy_factory(task, ckpt, device, latent, args.verbose)

    def with_encoder(task) -> bool:
        return args.with_encoder and args.latent != "encoder" and task.train.adaptor is not None

    results = {}
    progress = cli.Progress(sum(len(ckpts) * (evaluate_blocks(cfg) + len(args.terrains or ()) + 2 * with_encoder(task))
                                for _, task, ckpts in resolved), "Table II protocols")
    for name, task, ckpts in resolved:
        rows = []
        for ckpt in ckpts:
            print(f"[ftnet] evaluating {name}: {task.name} from {ckpt}")
            factory = factory_for(task, ckpt, args.latent)
            tick = lambda label, name=name: progress.done(f"{name} {label}")  # noqa: E731
            r = {"seed": cli.checkpoint_seed(ckpt), "checkpoint": str(ckpt),
                 **evaluate(task, factory, device, cfg, tick)}
            if args.terrains:
                r["terrains"] = terrain_success(task, factory, device, cfg, tuple(args.terrains), tick)
            if with_encoder(task):
                r["encoder"] = recovery_rates(task, factory_for(task, ckpt, "encoder"), device, cfg,
                                              lambda label: tick(f"E_theta {label}"))
            rows.append(r)
            print(f"[ftnet] {name} (seed {r['seed']}): "
                  + ", ".join(f"{k} {r[k]:.3f}" for k in ("FD_0.3", "FD_0.1", "SsR", "DynR", "FTL")))
        results[name] = {"task": task.name, "checkpoint": rows[0]["checkpoint"] if len(rows) == 1 else
                         [r["checkpoint"] for r in rows], **over_seeds(rows, cfg)}
        if len(rows) > 1:
            print(f"[ftnet] {name}, mean of {len(rows)} seeds: "
                  + ", ".join(f"{k} {results[name][k]:.3f}" for k in ("FD_0.3", "FD_0.1", "SsR", "DynR", "FTL")))
    progress.close()
    card = cli.card_name(device)
    groups = table_groups({name: task for name, task, _ in resolved}, args.title)
    command = cli.command_line("python -m ftnet.eval", argv)
    out = {"date": date.today().isoformat(), "device": device, "card": card, "command": command, "latent": args.latent,
           "protocol": dataclasses.asdict(cfg), "variants": results, "tables": dict(groups)}
    md = "\n".join(markdown_table({n: results[n] for n in rows}, title, note=i == len(groups) - 1)
                   for i, (title, rows) in enumerate(groups))  # the rates note once, under the last table
    return cli.write_results(args.out, out, md)


if __name__ == "__main__":
    main()
