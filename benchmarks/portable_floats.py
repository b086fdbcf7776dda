"""What portable floats cost: SB3 gradient updates of each lesson's agent with the machine's own
code paths against portable floats (``COURSE_PORTABLE_FLOATS=1``: MKL's ``MKL_CBWR=COMPATIBLE``
and torch's baseline kernels, ``ATEN_CPU_CAPABILITY=default``; see ``course_lib.torch_setup``).

Both libraries read their setting at their first use, so each setting runs in a process of its own; the two
alternate over the rounds so that other work on the machine slows both alike, and each counts
its fastest round. Prints, per lesson, milliseconds per update (``agent.train``) and the ratio::

    python benchmarks/portable_floats.py            # every lesson, about two minutes
    python benchmarks/portable_floats.py --lessons quadruped ball_balance --rounds 5

A report, not a test: nothing is asserted about the speeds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

#: Gradient updates timed per round (after as many untimed ones).
UPDATES = 30


def measure(lesson_name: str) -> float:
    """Seconds per gradient update of ``lesson_name``'s agent, in this process (one torch thread)."""
    import time

    import course_lib
    from course_lib.agents.builders import agent_algorithm, build_agent

    course_lib.configure_torch(1)
    lesson = course_lib.get_lesson(lesson_name)
    env = lesson.make_env()
    agent = build_agent(agent_algorithm(lesson.algorithm), env, config=lesson.load_config(), seed=0)
    agent.learn(total_timesteps=agent.learning_starts + agent.batch_size + 1, log_interval=None)  # fill the buffer
    agent.train(gradient_steps=UPDATES, batch_size=agent.batch_size)  # untimed: first calls allocate
    t0 = time.perf_counter()
    agent.train(gradient_steps=UPDATES, batch_size=agent.batch_size)
    return (time.perf_counter() - t0) / UPDATES


def _child(lesson_name: str, portable: bool) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("MKL_CBWR", "ATEN_CPU_CAPABILITY")}
    env.update(COURSE_SHORT="", COURSE_PORTABLE_FLOATS="1" if portable else "0")
    out = subprocess.run(
        [sys.executable, __file__, "--child", lesson_name], env=env, capture_output=True, text=True, check=True
    ).stdout
    return float(json.loads(out.strip().splitlines()[-1])["seconds_per_update"])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--lessons", nargs="+", metavar="NAME", help="only these lessons (default: all)")
    p.add_argument("--rounds", type=int, default=3, help="rounds per setting; the fastest counts (default 3)")
    p.add_argument("--child", metavar="NAME", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        print(json.dumps({"seconds_per_update": measure(args.child)}))
        return 0
    from course_lib.lessons import LESSONS

    names = args.lessons or list(LESSONS)
    print(f"{'lesson':<22} {'default ms':>11} {'portable ms':>12} {'ratio':>6}")
    for name in names:
        best = {False: float("inf"), True: float("inf")}
        for _ in range(args.rounds):
            for portable in best:
                best[portable] = min(best[portable], _child(name, portable))
        default, portable = best[False] * 1e3, best[True] * 1e3
        print(f"{name:<22} {default:>11.2f} {portable:>12.2f} {portable / default:>6.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
