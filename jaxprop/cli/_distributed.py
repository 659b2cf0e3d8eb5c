"""Several processes for `jaxprop grid` and `jaxprop batch`: the flags that join a `jax.distributed` group.

Every process runs the same command with its own `--process-id`; process 0 (or the host of `--coordinator`) runs
the coordinator. docs/scale-out.md has the launch commands.
"""

from __future__ import annotations

import argparse

MAX_PROCESSES = 4096


def add_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group(
        "several processes", "run this command in P processes joined by jax.distributed (all three flags, or none)"
    )
    group.add_argument("--coordinator", metavar="HOST:PORT", help="address of process 0's coordinator")
    group.add_argument("--num-processes", type=int, metavar="P", help="how many processes run this command")
    group.add_argument("--process-id", type=int, metavar="I", help="this process's index, 0 .. P - 1")


def requested(args: argparse.Namespace) -> bool:
    """True if the command is to join a group of processes; a ValueError naming the flag if the flags are
    incomplete or out of range (checked before JAX starts)."""
    given = [args.coordinator is not None, args.num_processes is not None, args.process_id is not None]
    if not any(given):
        return False
    if not all(given):
        raise ValueError("--coordinator, --num-processes and --process-id go together")
    host, sep, port = args.coordinator.rpartition(":")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"--coordinator must be HOST:PORT with a port from 1 to 65535, got {args.coordinator!r}")
    if not 1 <= args.num_processes <= MAX_PROCESSES:
        raise ValueError(f"--num-processes must be from 1 to {MAX_PROCESSES}, got {args.num_processes}")
    if not 0 <= args.process_id < args.num_processes:
        raise ValueError(f"--process-id must be from 0 to {args.num_processes - 1}, got {args.process_id}")
    return True


def initialize(args: argparse.Namespace, timeout_s: int = 300) -> None:
    """Join the group (`jax.distributed.initialize`), with gloo for collectives between CPU processes."""
    import jax

    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(args.coordinator, num_processes=args.num_processes, process_id=args.process_id,
                               initialization_timeout=timeout_s)  # fmt: skip


def is_writer() -> bool:
    """Whether this process prints and writes the command's shared results (process 0, or the only process)."""
    import jax

    return jax.process_index() == 0
