"""Time and size of the animation of a 300-step run of the built-in default scenario.

    python benchmarks/bench_render.py                        # cooperative (the default), GIF + MP4
    python benchmarks/bench_render.py --controller selfish   # a quicker run to animate
    python benchmarks/bench_render.py --run-dir DIR          # animate a stored run instead

Simulates the run once (not timed) into a temporary folder, or takes ``--run-dir``,
then times ``saropt.render.render_run`` from the files alone (loading, drawing,
quantising, encoding) for each format, ``--repeat`` times, and prints the best and
median wall time, the size and the frame count.  MP4 is skipped without imageio-ffmpeg.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from saropt.api import run_scenario, with_overrides
from saropt.render import ffmpeg_available, render_run
from saropt.world.scenario import default_scenario


def _frames(path: Path, fmt: str) -> int:
    if fmt == "gif":
        import imageio.v3 as iio

        return int(iio.improps(path, plugin="pillow", index=None).shape[0])
    import imageio.v2 as iio2

    reader = iio2.get_reader(path, format="FFMPEG")
    try:
        return int(reader.count_frames())
    finally:
        reader.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default=None, help="default: the scenario's (cooperative)")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fps", type=int, default=10)
    ap.add_argument("--formats", default="gif,mp4")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--run-dir", help="a stored run to animate (skips the simulation)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.run_dir:
            run_dir = Path(args.run_dir)
        else:
            run_dir = Path(tmp) / "run"
            scn = with_overrides(default_scenario(), controller=args.controller, steps=args.steps,
                                 seed=args.seed)
            t0 = time.perf_counter()
            run_scenario(scn, run_dir, plots=False)
            print(f"simulated {scn.name} ({scn.controller}), {scn.steps} steps, seed {scn.seed}: "
                  f"{time.perf_counter() - t0:.1f} s (not part of the render times)")
        print(f"{'format':6s} {'best s':>7s} {'median s':>9s} {'MB':>6s} {'frames':>7s}")
        for fmt in args.formats.split(","):
            if fmt == "mp4" and not ffmpeg_available():
                print(f"{fmt:6s} skipped: imageio-ffmpeg is not installed")
                continue
            out = Path(tmp) / f"animation.{fmt}"
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                render_run(run_dir, out=out, fps=args.fps)
                times.append(time.perf_counter() - t0)
            print(f"{fmt:6s} {min(times):7.2f} {statistics.median(times):9.2f} "
                  f"{out.stat().st_size / 1e6:6.2f} {_frames(out, fmt):7d}")


if __name__ == "__main__":
    main()
