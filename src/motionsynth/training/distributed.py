"""Devices and multi-process training through torch.distributed (launched by torchrun)."""

from __future__ import annotations

import atexit
import os
from dataclasses import dataclass

import torch
import torch.distributed as dist

from motionsynth.core.errors import ConfigError

DEVICES = ("auto", "cpu", "cuda", "mps")


@dataclass(frozen=True)
class Context:
    rank: int
    world: int
    device: torch.device

    @property
    def main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world > 1


def select_device(name: str = "auto", local_rank: int = 0) -> torch.device:
    """``auto``: CUDA, else Apple MPS, else CPU; or exactly the one named."""
    if name not in DEVICES and not name.startswith("cuda:"):
        raise ConfigError(f"unknown device {name!r}; valid: {', '.join(DEVICES)} or cuda:N")
    if name == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda", local_rank)
        if getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available():
            return torch.device("mps")
        return torch.device("cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device {name!r} asked for, but CUDA is not available here")
    if name == "cuda":
        return torch.device("cuda", local_rank)
    if name == "mps" and not (getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available()):
        raise ConfigError("device 'mps' asked for, but MPS is not available here")
    return torch.device(name)


def local_rank() -> int:
    return int(os.environ.get("LOCAL_RANK", "0"))


def world() -> tuple[int, int]:
    """(rank, world size) of this process in a torchrun launch; (0, 1) alone."""
    return int(os.environ.get("RANK", "0")), int(os.environ.get("WORLD_SIZE", "1"))


def setup(device_name: str = "auto") -> Context:
    """One process of a torchrun launch (or a single process): nccl on CUDA, gloo otherwise."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    device = select_device(device_name, local_rank)
    if world > 1 and not dist.is_initialized():
        if device.type == "cuda":
            torch.cuda.set_device(device)
        init_group("nccl" if device.type == "cuda" else "gloo")
    return Context(rank=rank, world=world, device=device)


def init_group(backend: str) -> None:
    """Join the torchrun process group, and leave it at exit while the interpreter is still
    whole: a gloo group left to interpreter finalization can abort the process ("terminate
    called without an active exception", seen once in about ten two-process test runs)."""
    dist.init_process_group(backend=backend)
    atexit.register(teardown)


def teardown() -> None:
    """Leave the process group: wait for every rank first, so that no rank tears its connections
    down while another still uses them, then destroy it."""
    if dist.is_initialized():
        try:
            dist.barrier()
        except RuntimeError:  # another rank is gone already (it failed): leave anyway
            pass
        dist.destroy_process_group()


def barrier() -> None:
    if dist.is_initialized():
        dist.barrier()
