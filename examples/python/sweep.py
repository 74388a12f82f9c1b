"""Sweeps optimization levels and samples per pixel over a scene and plots render time
against error (RMSE against a converged reference), one line per level.

    python examples/python/sweep.py examples/scenes/cornell_box.toml --size 128x128 \
        --levels 0,2,3 --spp 1,4,16,64 --reference-spp 512 --out sweep.svg

Needs only the package (`pip install ./python`): the plot is an SVG written here. The reference
is a level-0 render with another seed, so its noise is independent of the runs' (as `poxel
bench` makes its own).
"""

import argparse
import math
import sys

import numpy as np

import poxel

#: The reference's seed: not the scene's, so a run's samples are not the reference's first.
REFERENCE_SEED = 0x5EED


def sweep(scene, size, levels, spps, reference_spp):
    """(level, spp, render seconds, rmse) for every level and spp."""
    reference = poxel.render(
        scene, size=size, spp=reference_spp, level=0, seed=REFERENCE_SEED
    ).image.astype(np.float64)
    rows = []
    for level in levels:
        for spp in spps:
            result = poxel.render(scene, size=size, spp=spp, level=level)
            seconds = result.stats["seconds"]["render"]
            rmse = float(np.sqrt(np.mean((result.image - reference) ** 2)))
            rows.append((level, spp, seconds, rmse))
            print(f"-O{level} {spp:>5} spp  {seconds:9.4f} s  rmse {rmse:.6f}", flush=True)
    return rows


def svg(rows, title):
    """A log-log plot of seconds (x) against rmse (y), one polyline per level."""
    width, height, margin = 640, 420, 60
    xs = [math.log10(max(r[2], 1e-9)) for r in rows]
    ys = [math.log10(max(r[3], 1e-12)) for r in rows]
    x0, x1 = min(xs), max(xs) + 1e-9
    y0, y1 = min(ys), max(ys) + 1e-9

    def at(x, y):
        px = margin + (x - x0) / (x1 - x0) * (width - 2 * margin)
        py = height - margin - (y - y0) / (y1 - y0) * (height - 2 * margin)
        return f"{px:.1f},{py:.1f}"

    colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"]
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{height}" fill="white"/>',
        f'<text x="{width / 2}" y="20" text-anchor="middle">{title}</text>',
        f'<line x1="{margin}" y1="{height - margin}" x2="{width - margin}" '
        f'y2="{height - margin}" stroke="black"/>',
        f'<line x1="{margin}" y1="{margin}" x2="{margin}" y2="{height - margin}" stroke="black"/>',
        f'<text x="{width / 2}" y="{height - 20}" text-anchor="middle">render seconds '
        f'(log, {10 ** x0:.3g} to {10 ** x1:.3g})</text>',
        f'<text x="15" y="{height / 2}" transform="rotate(-90 15 {height / 2})" '
        f'text-anchor="middle">RMSE (log, {10 ** y0:.3g} to {10 ** y1:.3g})</text>',
    ]
    levels = sorted({r[0] for r in rows})
    for k, level in enumerate(levels):
        colour = colours[k % len(colours)]
        points = [at(x, y) for r, x, y in zip(rows, xs, ys) if r[0] == level]
        parts.append(
            f'<polyline class="level" fill="none" stroke="{colour}" points="{" ".join(points)}"/>'
        )
        for p in points:
            cx, cy = p.split(",")
            parts.append(f'<circle cx="{cx}" cy="{cy}" r="3" fill="{colour}"/>')
        parts.append(
            f'<text x="{width - margin - 40}" y="{margin + 16 * k}" fill="{colour}">-O{level}</text>'
        )
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def numbers(text):
    return [int(x) for x in text.split(",") if x]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default="examples/scenes/cornell_box.toml")
    parser.add_argument("--size", default="96x96", help="WxH")
    parser.add_argument("--levels", type=numbers, default=[0, 2, 3])
    parser.add_argument("--spp", type=numbers, default=[1, 4, 16])
    parser.add_argument("--reference-spp", type=int, default=256)
    parser.add_argument("--out", default="sweep.svg")
    args = parser.parse_args(argv)
    width, height = (int(x) for x in args.size.lower().split("x"))
    rows = sweep(args.scene, (width, height), args.levels, args.spp, args.reference_spp)
    with open(args.out, "w") as f:
        f.write(svg(rows, f"{args.scene}: time against error"))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
