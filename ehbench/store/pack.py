"""Traces packed by the worker into the compressed chunks an HDF5 dataset with the shuffle
and deflate filters reads directly (the parent writes them with a direct chunk write)."""

from __future__ import annotations

import zlib

import numpy as np

from ehbench.sim.trajectory import CHANNELS
from ehbench.store.layout import CHANNEL_SETS, CHUNK_SAMPLES, DECIMATION, DEFLATE_LEVEL
from ehbench.store.records import PackedTrace, TraceOptions


def _shuffle(block: np.ndarray) -> bytes:
    """HDF5's shuffle filter: byte j of every element, then byte j + 1, ..."""
    return block.view(np.uint8).reshape(-1, block.itemsize).T.tobytes()


def _deflate(data: bytes) -> bytes:
    comp = zlib.compressobj(DEFLATE_LEVEL, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    return comp.compress(data) + comp.flush()


def pack_trace(data: np.ndarray, opts: TraceOptions) -> PackedTrace | None:
    """Select, decimate, cast and compress a trajectory ``data[k, j]`` (CHANNELS order) into
    chunks an HDF5 dataset with the shuffle and deflate filters reads directly."""
    if opts.mode == "none":
        return None
    names = CHANNEL_SETS[opts.channels]
    step = DECIMATION if opts.mode == "decimated" else 1
    dtype = np.float32 if opts.float32 else np.float64
    arr = np.ascontiguousarray(data[::step, [CHANNELS.index(c) for c in names]].T, dtype=dtype)
    n = arr.shape[1]
    chunk_len = max(1, min(n, CHUNK_SAMPLES))
    chunks = []
    for start in range(0, n, chunk_len):
        block = arr[:, start : start + chunk_len]
        if block.shape[1] < chunk_len:  # the last chunk is stored whole: pad it
            block = np.pad(block, ((0, 0), (0, chunk_len - block.shape[1])))
        chunks.append(_deflate(_shuffle(np.ascontiguousarray(block))))
    return PackedTrace(names, np.dtype(dtype).name, n, chunk_len, step, tuple(chunks))
