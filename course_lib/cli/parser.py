"""The command line's parser: every command's options, each checked as it is parsed (a whole
number in its range, say), and a usage error as one line that points to ``--help``."""

from __future__ import annotations

import argparse

from ..torch_setup import MAX_THREADS
from .commands import cmd_baseline, cmd_evaluate, cmd_list, cmd_simulate, cmd_train
from .messages import _one_line

#: The largest ``--seed``: numpy's global generator, which SB3 seeds, takes seeds below 2**32.
MAX_SEED = 2**32 - 1


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line that points to ``--help``."""

    def error(self, message):
        self.exit(2, f"error: {_one_line(message)} (see `{self.prog} --help`)\n")


def _whole_number(minimum: int, maximum: int | None = None):
    """An argparse ``type``: a whole number of at least ``minimum`` (and at most ``maximum``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum or (maximum is not None and value > maximum):
            wanted = f"from {minimum} to {maximum}" if maximum is not None else f"of at least {minimum}"
            raise argparse.ArgumentTypeError(f"give a whole number {wanted}, not {text!r}")
        return value

    parse.__name__ = "whole number"  # argparse names the type in some messages
    return parse


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m course_lib",
        description="rl-course lessons: train, simulate and evaluate agents.",
        epilog="environment variables: COURSE_SHORT, COURSE_TORCH_THREADS, COURSE_PORTABLE_FLOATS, COURSE_PRETRAINED_DIR, "
        "RAY_ADDRESS (see course_lib/settings.py)",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the lessons").set_defaults(func=cmd_list)

    def common(p):
        p.add_argument("lesson", help="lesson name (see `list`)")
        p.add_argument("--seed", type=_whole_number(0, MAX_SEED), default=0, help="random seed (default 0)")
        p.add_argument(
            "--threads",
            type=_whole_number(1, MAX_THREADS),
            help="torch threads (default: $COURSE_TORCH_THREADS, else 1, the fastest for these small networks)",
        )
        p.add_argument(
            "--portable-floats",
            action="store_true",
            default=None,
            help="the same numbers on every x86 CPU, Intel or AMD (MKL_CBWR=COMPATIBLE, ATEN_CPU_CAPABILITY=default; "
            "updates 1.7-3x slower); default: $COURSE_PORTABLE_FLOATS",
        )

    def run_folder(p, default: str):
        p.add_argument("--resume", action="store_true", help="continue from the last checkpoint in the run directory")
        p.add_argument(
            "--overwrite",
            action="store_true",
            help="start afresh in a run directory that holds a run, deleting that run (without it, such a directory is refused)",
        )
        p.add_argument("--run-dir", help=f"checkpoint directory (default {default})")

    p = sub.add_parser("train", help="train a lesson's agent (checkpoints under runs/)")
    common(p)
    run_folder(p, "runs/<pretrained>_seed<seed>")
    p.add_argument(
        "--max-episodes", type=_whole_number(1), help="override the config's maximum episodes (generations for ES-TD3)"
    )
    p.add_argument(
        "--publish", action="store_true", help="if the agent passes the bar, copy it to pretrained/ and update the manifest"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (for logs)")
    p.add_argument(
        "--original-reward",
        action="store_true",
        help="legged lessons: train on the original example's reward (the course's added terms at 0)",
    )
    p.add_argument(
        "--init-from",
        metavar="AGENT_ZIP",
        help="warm start: the networks from a saved agent of this lesson (ES-TD3: with the config's warm_start_es options)",
    )
    p.add_argument(
        "--workers",
        type=_whole_number(0),
        help="ES-TD3: population evaluation processes (0: in this process); the results are the same for any value",
    )
    p.add_argument(
        "--ray-address",
        metavar="HOST:PORT",
        help="ES-TD3: evaluate the population on this Ray cluster (started with `ray start --head`); "
        "with --workers, that many Ray workers (default: $RAY_ADDRESS, where set)",
    )
    p.add_argument(
        "--until-bar",
        action="store_true",
        help="once the stop criterion is met, keep training until the agent also passes the lesson's bar",
    )
    p.add_argument(
        "--confirm",
        type=_whole_number(0),
        default=0,
        metavar="N",
        help=(
            "with --until-bar: stop only if the agent also passes the bar on N more resets "
            "(fresh seeds, clear of the check's own, the training evaluator's and the tests'; default 0: none)"
        ),
    )
    p.add_argument(
        "--until-no-falls",
        type=_whole_number(1),
        metavar="N",
        help="once the stop criterion is met, keep training until the agent falls in none of N resets (seeds 0, ...)",
    )
    p.add_argument(
        "--from-stage",
        type=_whole_number(1),
        metavar="N",
        help="run the lesson's recipe from stage N, starting from the shipped agent of the stage before (or --init-from)",
    )
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("baseline", help="train the plain-TD3 baseline of an ES-TD3 lesson for a step budget")
    common(p)
    p.add_argument("--steps", type=_whole_number(1), required=True, help="environment steps (use the ES run's total_steps)")
    run_folder(p, "runs/<lesson>_td3_baseline_seed<seed>")
    p.add_argument("--output", help="where to write the history JSON (default <run-dir>/final.result.json)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (for logs)")
    p.set_defaults(func=cmd_baseline)

    for name, func, text in (
        ("simulate", cmd_simulate, "run one episode and print its metrics"),
        ("evaluate", cmd_evaluate, "check the success bar"),
    ):
        p = sub.add_parser(name, help=text)
        common(p)
        p.add_argument(
            "--agent", default="pretrained", help="'pretrained' (default), 'untrained', or a path to a saved agent .zip"
        )
        if name == "simulate":
            p.add_argument("--plot", help="save a figure of the episode to this file (png, svg, pdf)")
        else:
            p.add_argument("--episodes", type=_whole_number(1), help="evaluation episodes (default: the bar's)")
        p.set_defaults(func=func)
    return parser
