"""Traces packed by the worker into the compressed chunks an HDF5 dataset reads directly
(the parent writes them with a direct chunk write): Blosc-LZ4 with byte shuffle (codec
``lz4``, HDF5 filter 32001 of ``hdf5plugin``) or HDF5's shuffle and deflate filters (codec
``zlib``)."""

from __future__ import annotations

import zlib
from functools import cache
from typing import Any

import numpy as np

from ehbench.sim.trajectory import CHANNELS
from ehbench.store.layout import BLOSC_LEVEL, CHANNEL_SETS, CHUNK_SAMPLES, DECIMATION, DEFLATE_LEVEL
from ehbench.store.records import PackedTrace, TraceOptions


def _shuffle(block: np.ndarray) -> bytes:
    """HDF5's shuffle filter: byte j of every element, then byte j + 1, ..."""
    return block.view(np.uint8).reshape(-1, block.itemsize).T.tobytes()


def _deflate(block: np.ndarray) -> bytes:
    comp = zlib.compressobj(DEFLATE_LEVEL, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    return comp.compress(_shuffle(block)) + comp.flush()


@cache
def _blosc() -> Any:
    """The blosc module, single-threaded (the workers are the parallelism; one thread also
    makes the bytes a function of the data alone)."""
    import blosc

    blosc.set_nthreads(1)
    return blosc


def _lz4(block: np.ndarray) -> bytes:
    """A Blosc frame (LZ4, byte shuffle): what HDF5's Blosc filter stores for the chunk."""
    b = _blosc()
    return b.compress(
        block.tobytes(), typesize=block.itemsize, clevel=BLOSC_LEVEL, shuffle=b.SHUFFLE,
        cname="lz4",
    )  # fmt: skip


_CODECS = {"lz4": _lz4, "zlib": _deflate}


def pack_trace(
    data: np.ndarray, opts: TraceOptions, n_planned: int | None = None
) -> PackedTrace | None:
    """Select, decimate, cast and compress a trajectory ``data[k, j]`` (CHANNELS order) into
    chunks an HDF5 dataset with the codec's filters reads directly.

    The chunk length is that of the planned run (``n_planned`` samples, else those given),
    at most CHUNK_SAMPLES: a run that stopped early has the chunk length of the complete
    runs of its kind, so that its traces go into the same dataset (one per trace layout in
    format 2), in a last chunk padded with zeros."""
    if opts.mode == "none":
        return None
    names = CHANNEL_SETS[opts.channels]
    step = DECIMATION if opts.mode == "decimated" else 1
    dtype = np.float32 if opts.float32 else np.float64
    arr = np.ascontiguousarray(data[::step, [CHANNELS.index(c) for c in names]].T, dtype=dtype)
    n = arr.shape[1]
    planned = n if n_planned is None else max(n, -(-n_planned // step))
    chunk_len = max(1, min(planned, CHUNK_SAMPLES))
    compress = _CODECS[opts.codec]
    chunks = []
    for start in range(0, n, chunk_len):
        block = arr[:, start : start + chunk_len]
        if block.shape[1] < chunk_len:  # the last chunk is stored whole: pad it
            block = np.pad(block, ((0, 0), (0, chunk_len - block.shape[1])))
        chunks.append(compress(np.ascontiguousarray(block)))
    return PackedTrace(
        names, np.dtype(dtype).name, n, chunk_len, step, tuple(chunks), codec=opts.codec
    )
