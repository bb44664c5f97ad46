"""The ``handover-gym`` command line.

Each sub-command lives in the module that owns the work and is imported only when it is
called, so ``handover-gym --help`` stays fast and a broken optional piece (torch, say) does
not take the whole CLI down. A sub-command module exposes ``main(argv: list[str]) -> int``
and builds its own :mod:`argparse` parser.

Expected errors never end in a traceback: an error of the user's input or files
(:data:`EXPECTED_ERRORS`: ``ValueError`` and our own error types derived from it, such as the
runner's ``ResultsMismatch``; ``OSError`` including ``FileNotFoundError``; and Gymnasium's
``gymnasium.error.Error``, e.g. a negative seed) is printed as one line on stderr,
``handover-gym COMMAND: error: ...``, with exit code 2; Ctrl-C exits with 130, SIGTERM the same
way (workers stopped, results kept, resumable) with 143. Any other exception is a bug and
keeps its traceback: a ``TypeError`` too (the code that reads a user's input turns a value of
the wrong type into a ``ValueError`` naming it). Set the environment variable
``HANDOVER_GYM_TRACEBACK=1`` to see the traceback of an expected error too.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
import threading

#: Errors of the user's input and files: one line on stderr and exit code 2.
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError)
#: Exit code of a command interrupted with Ctrl-C (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130
#: Exit code of a command stopped with SIGTERM (128 + SIGTERM, by the same convention).
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on SIGTERM, so a terminated command unwinds as an
    interrupted one: worker processes stopped, results written so far kept, resumable."""


def _on_sigterm(signum: int, frame: object) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once
    raise Terminated()


#: sub-command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("handover_gym.evaluation.demo", "run a few seeded hand-overs and print each outcome"),
    "benchmark": (
        "handover_gym.evaluation.benchmark",
        "score policies on a scenario suite and print the leaderboard (the main job)",
    ),
    "make-dataset": (
        "handover_gym.evaluation.detector_data",
        "record labelled force/torque windows from HandOver-v0",
    ),
    "train-detector": (
        "handover_gym.evaluation.detector_train",
        "rebuild the bundled WPT-RVM detector model from scratch",
    ),
    "detector-report": (
        "handover_gym.evaluation.detector_study",
        "reproduce the LAAS detector study (Tables 1-2, Figs. 13-14)",
    ),
    "train-policy": (
        "handover_gym.evaluation.training",
        "train a release policy with stable-baselines3",
    ),
    "squeeze-study": (
        "handover_gym.evaluation.squeeze.study",
        "reproduce the CTU haptic classification study on Squeeze-v0",
    ),
    "validate-physics": (
        "handover_gym.evaluation.physics_report",
        "measure HandOver-v1's partner, collisions and wrist signal against KTH and datasheets",
    ),
    "render": (
        "handover_gym.evaluation.render",
        "render a frame or a video of a hand-over episode",
    ),
    "export-minari": (
        "handover_gym.evaluation.minari_export",
        "record a suite's or results file's episodes as a Minari offline-RL dataset",
    ),
}


def _usage() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = ["usage: handover-gym COMMAND [options]", "", "commands:"]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "Run 'handover-gym COMMAND --help' for a command's options."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Dispatch ``argv`` (default: ``sys.argv[1:]``) to a sub-command; return its exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(_usage())
        return 0
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"handover-gym: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    try:
        module = importlib.import_module(COMMANDS[name][0])
    except ModuleNotFoundError as err:
        if (err.name or "handover_gym").partition(".")[0] == "handover_gym":
            raise  # our own module is missing: a broken install, not an optional piece
        print(
            f"handover-gym {name}: error: it needs the package {err.name!r}, which is not "
            "installed",
            file=sys.stderr,
        )
        return 2
    handle_term = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    )
    if handle_term:
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        code: int = module.main(rest)
    except KeyboardInterrupt as err:
        what = "terminated" if isinstance(err, Terminated) else "interrupted"
        print(f"\nhandover-gym {name}: {what}", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(err, Terminated) else EXIT_INTERRUPTED
    except Exception as err:
        if not expected_error(err) or os.environ.get("HANDOVER_GYM_TRACEBACK"):
            raise
        print(f"handover-gym {name}: error: {_one_line(err)}", file=sys.stderr)
        return 2
    finally:
        if handle_term:
            terminated = signal.getsignal(signal.SIGTERM) != _on_sigterm
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if handle_term and terminated and code == EXIT_INTERRUPTED:
        return EXIT_TERMINATED  # the command caught the interrupt itself (the benchmark does)
    return code


def expected_error(err: BaseException) -> bool:
    """Whether ``err`` is an error of the user's input: :data:`EXPECTED_ERRORS` or Gymnasium's
    own ``gymnasium.error.Error`` (a negative seed, an unknown env id)."""
    if isinstance(err, EXPECTED_ERRORS):
        return True
    gym_errors = sys.modules.get("gymnasium.error")
    return gym_errors is not None and isinstance(err, gym_errors.Error)


def _one_line(err: BaseException) -> str:
    """The error's message on one line (its type when it has no message)."""
    text = " ".join(str(err).split())
    return text or type(err).__name__


if __name__ == "__main__":
    raise SystemExit(main())
