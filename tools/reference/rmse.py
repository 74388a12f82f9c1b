"""Root-mean-square error of linear EXR images against a reference, over every pixel and RGB
channel, and the relative difference of their means (a bias check: the mean of a converged
image is what both renderers must agree on).

    python3 -m venv /tmp/exr && /tmp/exr/bin/pip install openexr numpy
    /tmp/exr/bin/python tools/reference/rmse.py REFERENCE.exr IMAGE.exr [IMAGE.exr ...]

prints one JSON line per image: its RMSE, its mean and the reference's. Poxel and Cycles both
write 32-bit float RGB(A); only R, G and B are compared.
"""
import json
import sys

import numpy as np
import OpenEXR


def rgb(path):
    """The image at `path` as an H x W x 3 float64 array."""
    with OpenEXR.File(path) as f:
        channels = f.channels()
        if "RGB" in channels:
            pixels = channels["RGB"].pixels
        elif "RGBA" in channels:
            pixels = channels["RGBA"].pixels[..., :3]
        else:
            pixels = np.stack([channels[c].pixels for c in "RGB"], axis=-1)
    return np.asarray(pixels, dtype=np.float64)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    reference = rgb(sys.argv[1])
    for path in sys.argv[2:]:
        image = rgb(path)
        if image.shape != reference.shape:
            sys.exit(f"{path}: {image.shape} pixels, the reference has {reference.shape}")
        error = float(np.sqrt(np.mean((image - reference) ** 2)))
        print(
            json.dumps(
                {
                    "image": path,
                    "rmse": error,
                    "mean": float(image.mean()),
                    "reference_mean": float(reference.mean()),
                }
            )
        )


main()
