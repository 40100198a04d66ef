"""Frames and tiles on a Dask cluster: ``penumbra.farm.render``.

A sequence is a list of scene files, one a frame (``shot.0001.toml``, ``shot.0002.toml``,
...). Each frame is split into a grid of tiles; every (frame, tile) is one Dask task that
runs the ``penumbra`` command-line binary (``penumbra render SCENE --crop X0,Y0,X1,Y1``),
the same binary an OpenJD farm runs (``penumbra farm-template``), and each frame's tiles
are assembled by a dependent task (``penumbra merge``) into the very bytes of the frame
rendered on one machine. Nothing here needs the Python extension: only the binary, on
every worker.

The workers must see the same files as the client: the scenes, their meshes and the output
folder (shared storage, as on any render farm). Each task writes its tile through a
temporary file renamed into place, so a task killed part way (a worker lost, a node
preempted) leaves nothing behind and is simply run again, up to ``retries`` more times
for a failure (Dask reschedules a task whose worker died on its own, up to its
``distributed.scheduler.allowed-failures``).

Example, on two local worker processes (a real cluster: docs/farm.md)::

    from dask.distributed import Client, LocalCluster
    from penumbra import farm

    with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
        images = farm.render(["shot.0001.toml", "shot.0002.toml"], client,
                             tiles=(4, 4), out="frames", args=["--spp", "4"])
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import uuid
from pathlib import Path
from typing import Iterable, Sequence

__all__ = ["render", "find_binary", "tiles"]

_SIZE_FLAGS = ("--width", "--height")
# The render flags each task sets itself.
_RESERVED = ("--crop", "-o", "--output", "-q", "--quiet")


def find_binary(penumbra: str | os.PathLike | None = None) -> str:
    """The ``penumbra`` binary to run: ``penumbra`` when given, else the environment's
    ``PENUMBRA_BIN``, else ``penumbra`` on the ``PATH``. Raises ``FileNotFoundError``
    naming where it looked."""
    if penumbra is not None:
        p = str(penumbra)
    elif os.environ.get("PENUMBRA_BIN"):
        p = os.environ["PENUMBRA_BIN"]
    else:
        found = shutil.which("penumbra")
        if found is None:
            raise FileNotFoundError(
                "penumbra: not on the PATH and PENUMBRA_BIN is not set: expected the "
                "binary (cargo install --locked --path .) or penumbra=PATH"
            )
        p = found
    if shutil.which(p) is None:
        raise FileNotFoundError(f"{p}: expected an executable penumbra binary")
    return p


def _libc_prctl():
    # Resolved once, in the parent: the child of a fork in a threaded process must not
    # load libraries.
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _libc_prctl()
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    # Linux: the child gets SIGKILL when the worker that started it dies, so that a killed
    # worker leaves no render running on.
    _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGKILL))


def _run(cmd: Sequence[str]) -> str:
    """Runs ``cmd``; its stdout, or a ``RuntimeError`` with the command and its stderr."""
    pre = _die_with_parent if _PRCTL is not None else None
    r = subprocess.run(
        list(cmd), stdin=subprocess.DEVNULL, capture_output=True, text=True, preexec_fn=pre
    )
    if r.returncode != 0:
        raise RuntimeError(
            f"{' '.join(cmd)}: exit status {r.returncode}\n{r.stderr.strip()}"
        )
    return r.stdout


def _size_args(args: Sequence[str]) -> list[str]:
    """The ``--width``/``--height`` flags among ``args`` (they change the tiles)."""
    out, it = [], iter(range(len(args)))
    for i in it:
        a = args[i]
        if a in _SIZE_FLAGS and i + 1 < len(args):
            out += [a, args[i + 1]]
            next(it, None)
        elif a.split("=", 1)[0] in _SIZE_FLAGS:
            out.append(a)
    return out


def tiles(scene: str | os.PathLike, grid: tuple[int, int] = (4, 4), *,
          args: Sequence[str] = (), penumbra: str | None = None) -> list[str]:
    """The crops ``X0,Y0,X1,Y1`` of ``scene``'s image in a ``(cols, rows)`` grid, row by
    row from the top left (``penumbra tiles``; ``--width``/``--height`` in ``args`` apply)."""
    cols, rows = grid
    cmd = [find_binary(penumbra), "tiles", str(scene), "--tiles", f"{cols}x{rows}"]
    return _run(cmd + _size_args(args)).split()


def _render_tile(binary: str, scene: str, crops: list[str], k: int, part: str,
                 args: list[str]) -> str:
    _run([binary, "render", scene, "--crop", crops[k], "--quiet", "-o", part, *args])
    return part


def _merge(binary: str, out: str, parts: list[str], *_done) -> str:
    _run([binary, "merge", "-o", out, *parts])
    return out


def _progress(futures: list, what: str, stream) -> None:
    """A one-line progress bar on ``stream`` while ``futures`` complete."""
    from distributed import as_completed

    n, width = len(futures), 30
    for i, _ in enumerate(as_completed(futures), 1):
        bar = "#" * (width * i // n)
        stream.write(f"\r{what} [{bar:<{width}}] {i}/{n}")
        stream.flush()
    stream.write("\n")
    stream.flush()


def render(frames: Iterable[str | os.PathLike], client, tiles: tuple[int, int] = (4, 4), *,
           out: str | os.PathLike = "frames", format: str = "png",
           parts: str | os.PathLike | None = None, args: Sequence[str] = (),
           threads: int | None = None, penumbra: str | os.PathLike | None = None,
           retries: int = 3, progress: bool = True, keep_parts: bool = False) -> list[Path]:
    """Renders the scene files ``frames`` (one a frame) on the Dask ``client``'s cluster,
    each split into ``tiles = (cols, rows)`` tiles, and returns the frames' images
    ``out/STEM.png`` (or ``.exr`` with ``format="exr"``), in order, once all are written.

    One task per (frame, tile) runs ``penumbra render SCENE --crop ... ARGS`` into
    ``parts`` (default ``out/parts``; EXR, lossless), and one task per frame, depending on
    its tiles, runs ``penumbra merge``: the image has the bytes of ``penumbra render SCENE
    -o out/STEM.png ARGS`` on one machine. ``args`` are more ``penumbra render`` flags
    (``--spp 4``, ``--shadows sampled``, ``--width 1920``...); ``threads`` is each task's
    ``--threads`` (default: all the worker's cores). A failing task is retried up to
    ``retries`` times; then its error, with penumbra's message, is raised here.
    ``progress`` draws a bar on stderr. The parts are removed once every frame is merged,
    unless ``keep_parts``. ``penumbra``: the binary (default: ``PENUMBRA_BIN``, else the ``PATH``),
    which must be at that path on every worker.
    """
    if format not in ("png", "exr"):
        raise ValueError(f"format={format!r}: expected 'png' or 'exr'")
    cols, rows = tiles
    if not (isinstance(cols, int) and isinstance(rows, int) and cols >= 1 and rows >= 1):
        raise ValueError(f"tiles={tiles!r}: expected (cols, rows), whole numbers from 1")
    binary = find_binary(penumbra)
    frames = [Path(f).absolute() for f in frames]
    if not frames:
        raise ValueError("frames: expected at least one scene file")
    stems = [f.stem for f in frames]
    for i, s in enumerate(stems):
        if s in stems[:i]:
            raise ValueError(
                f"{frames[i]}: its frame name {s!r} is also that of "
                f"{frames[stems.index(s)]}: expected scene files with different names"
            )
    out = Path(out).absolute()
    parts_dir = Path(parts).absolute() if parts is not None else out / "parts"
    out.mkdir(parents=True, exist_ok=True)
    parts_dir.mkdir(parents=True, exist_ok=True)
    args = [str(a) for a in args]
    for a in args:
        if a.split("=", 1)[0] in _RESERVED:
            raise ValueError(
                f"args: {a!r}: expected penumbra render flags other than --crop, -o/--output "
                "and -q/--quiet (each task sets its crop, its output and --quiet)"
            )
    if threads is not None:
        args += ["--threads", str(threads)]
    n = cols * rows
    # Keys unique to this call, so that no result of an earlier call is taken for it.
    job = uuid.uuid4().hex[:12]
    renders, merges, all_parts = [], [], []
    for scene, stem in zip(frames, stems):
        # The crops, planned on a worker (it reads the scene, as the renders will).
        crops = client.submit(
            tiles_of, binary, str(scene), (cols, rows), args,
            key=f"penumbra-tiles-{stem}-{job}", retries=retries, pure=False,
        )
        frame_parts = [str(parts_dir / f"{stem}.tile{k}.exr") for k in range(n)]
        tile_futures = [
            client.submit(
                _render_tile, binary, str(scene), crops, k, frame_parts[k], args,
                key=f"penumbra-render-{stem}-tile{k}-{job}", retries=retries,
                pure=False,
            )
            for k in range(n)
        ]
        renders += tile_futures
        all_parts += frame_parts
        merges.append(
            client.submit(
                _merge, binary, str(out / f"{stem}.{format}"), frame_parts, *tile_futures, key=f"penumbra-merge-{stem}-{job}", retries=retries,
                pure=False,
            )
        )
    if progress:
        what = f"penumbra: {len(frames)} frame{'' if len(frames) == 1 else 's'} x {n} tiles"
        _progress(renders + merges, what, sys.stderr)
    images = [Path(p) for p in client.gather(merges)]
    # Removed here, once every frame is merged, not by the merge tasks: a merge rerun (its
    # worker lost after it wrote the frame) still finds its parts.
    if not keep_parts:
        for p in all_parts:
            Path(p).unlink(missing_ok=True)
    return images


def tiles_of(binary: str, scene: str, grid: tuple[int, int], args: Sequence[str]) -> list[str]:
    """:func:`tiles` with the binary given (what a worker runs)."""
    return tiles(scene, grid, args=args, penumbra=binary)
