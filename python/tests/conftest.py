"""Shared fixtures: the repository, the `poxel` command line (built from the same source as
the package), and an OpenEXR reader of our own (the command writes float RGB scanlines with
ZIP compression), so renders can be compared with the command's files bit for bit."""

import os
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "examples" / "scenes"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def poxel_cli() -> Path:
    """The command line of this checkout: `$POXEL_BIN`, or `target/release/poxel` brought up
    to date with cargo (a no-op when CI has just built it)."""
    given = os.environ.get("POXEL_BIN")
    if given:
        return Path(given)
    subprocess.run(
        ["cargo", "build", "--release", "--bin", "poxel"],
        cwd=ROOT,
        check=True,
    )
    return ROOT / "target" / "release" / "poxel"


@pytest.fixture()
def cli(poxel_cli):
    """Runs the command line; returns the completed process (output as text)."""

    def run(*args, check=True):
        return subprocess.run(
            [str(poxel_cli), *map(str, args)],
            cwd=ROOT,
            check=check,
            capture_output=True,
            text=True,
        )

    return run


def _undo_zip(data: bytes, size: int) -> bytes:
    """OpenEXR's ZIP and ZIPS: zlib, then a byte predictor over two interleaved halves. A
    block that did not get smaller is stored as it is."""
    if len(data) == size:
        return data
    t = np.frombuffer(zlib.decompress(data), dtype=np.uint8).astype(np.int64)
    t[1:] -= 128
    t = (np.cumsum(t) & 0xFF).astype(np.uint8)
    half = (len(t) + 1) // 2
    out = np.empty_like(t)
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return out.tobytes()


def read_exr(path) -> np.ndarray:
    """The RGB float image of a single-part scanline OpenEXR file of FLOAT channels R, G, B
    (uncompressed, ZIPS or ZIP), as float32 of shape (height, width, 3)."""
    data = Path(path).read_bytes()
    assert data[:4] == b"\x76\x2f\x31\x01", "not an OpenEXR file"
    version = struct.unpack_from("<I", data, 4)[0]
    assert version & 0xFF == 2 and not version & 0x1E00, "not a single-part scanline file"
    at = 8
    attributes = {}
    while data[at] != 0:
        end = data.index(b"\0", at)
        name = data[at:end].decode()
        at = end + 1
        end = data.index(b"\0", at)
        kind = data[at:end].decode()
        at = end + 1
        (length,) = struct.unpack_from("<i", data, at)
        at += 4
        attributes[name] = (kind, data[at : at + length])
        at += length
    at += 1
    channels = []
    raw = attributes["channels"][1]
    i = 0
    while raw[i] != 0:
        end = raw.index(b"\0", i)
        name = raw[i:end].decode()
        (pixel_type,) = struct.unpack_from("<i", raw, end + 1)
        assert pixel_type == 2, f"channel {name} is not FLOAT"
        channels.append(name)
        i = end + 1 + 16
    assert sorted(channels) == ["B", "G", "R"], channels
    compression = attributes["compression"][1][0]
    lines = {0: 1, 2: 1, 3: 16}[compression]
    xmin, ymin, xmax, ymax = struct.unpack("<iiii", attributes["dataWindow"][1])
    width, height = xmax - xmin + 1, ymax - ymin + 1
    chunks = (height + lines - 1) // lines
    offsets = struct.unpack_from(f"<{chunks}Q", data, at)
    image = np.empty((height, width, 3), dtype=np.float32)
    order = {"R": 0, "G": 1, "B": 2}
    for offset in offsets:
        y, size = struct.unpack_from("<ii", data, offset)
        y -= ymin
        rows = min(lines, height - y)
        block = _undo_zip(data[offset + 8 : offset + 8 + size], rows * width * 12)
        samples = np.frombuffer(block, dtype="<f4").reshape(rows, len(channels), width)
        for c, name in enumerate(sorted(channels)):
            image[y : y + rows, :, order[name]] = samples[:, c, :]
    return image


def bits(a: np.ndarray) -> np.ndarray:
    """The bit patterns of a float32 array (equal bits: the same floats, NaNs and signs too)."""
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)
