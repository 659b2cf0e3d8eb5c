"""Several processes for `jaxprop grid` and `jaxprop batch`: the flags that join a `jax.distributed` group.

Every process runs the same command with its own `--process-id`; process 0 (or the host of `--coordinator`) runs
the coordinator. docs/scale-out.md has the launch commands.
"""

from __future__ import annotations

import argparse

from ._fit import number, whole_number

MAX_PROCESSES = 4096


def add_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group(
        "several processes", "run this command in P processes joined by jax.distributed (all three flags, or none)"
    )
    group.add_argument("--coordinator", metavar="HOST:PORT", help="address of process 0's coordinator")
    group.add_argument("--num-processes", type=whole_number, metavar="P", help="how many processes run this command")
    group.add_argument("--process-id", type=whole_number, metavar="I", help="this process's index, 0 .. P - 1")
    group.add_argument(
        "--join-timeout",
        type=number,
        default=120.0,
        metavar="S",
        help="give up, with one line and exit status 2, if the group has not formed within S seconds "
        "(1..3600, default 120)",
    )


def requested(args: argparse.Namespace) -> bool:
    """True if the command is to join a group of processes; a ValueError naming the flag if the flags are
    incomplete or out of range (checked before JAX starts)."""
    given = [args.coordinator is not None, args.num_processes is not None, args.process_id is not None]
    if not any(given):
        return False
    if not all(given):
        raise ValueError("--coordinator, --num-processes and --process-id go together")
    host, sep, port = args.coordinator.rpartition(":")
    # ASCII digits only: str.isdigit() also accepts full-width and other Unicode digits, which int() reads.
    if (
        not sep
        or not host
        or not host.isascii()
        or not (port.isascii() and port.isdigit())
        or not 1 <= int(port) <= 65535
    ):
        shown = args.coordinator if len(args.coordinator) <= 80 else args.coordinator[:80] + "..."
        raise ValueError(f"--coordinator must be HOST:PORT (ASCII) with a port from 1 to 65535, got {shown!r}")
    if not 1.0 <= args.join_timeout <= 3600.0:
        raise ValueError(f"--join-timeout must be from 1 to 3600 s, got {args.join_timeout:g}")
    if not 1 <= args.num_processes <= MAX_PROCESSES:
        raise ValueError(f"--num-processes must be from 1 to {MAX_PROCESSES}, got {args.num_processes}")
    if not 0 <= args.process_id < args.num_processes:
        raise ValueError(f"--process-id must be from 0 to {args.num_processes - 1}, got {args.process_id}")
    return True


def initialize(args: argparse.Namespace) -> None:
    """Join the group (`jax.distributed.initialize`), with gloo for collectives between CPU processes.

    Process 0 first checks that it can listen on the coordinator's port (a port in use crashed the coordinator). If
    the group has not formed within --join-timeout seconds, the process ends with one line on stderr and exit
    status 2 (JAX's own timeout, later, aborts with a C++ stack dump)."""
    import os
    import socket
    import threading

    import jax

    host, _, port = args.coordinator.rpartition(":")
    if args.process_id == 0:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as probe:
            try:
                probe.bind((host.strip("[]"), int(port)))
            except OSError as error:
                raise ValueError(
                    f"--coordinator {args.coordinator}: cannot listen there ({error.strerror}); is the port in use?"
                ) from None

    def give_up() -> None:
        message = (
            f"jaxprop {args.command}: error: the group of {args.num_processes} processes did not form within "
            f"{args.join_timeout:g} s (--join-timeout); is every process started?\n"
        )
        os.write(2, message.encode())
        os._exit(2)

    timer = threading.Timer(args.join_timeout, give_up)
    timer.daemon = True
    timer.start()
    try:
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
        jax.distributed.initialize(
            args.coordinator,
            num_processes=args.num_processes,
            process_id=args.process_id,
            initialization_timeout=int(args.join_timeout) + 60,
        )
    finally:
        timer.cancel()


def is_writer() -> bool:
    """Whether this process prints and writes the command's shared results (process 0, or the only process)."""
    import jax

    return jax.process_index() == 0
