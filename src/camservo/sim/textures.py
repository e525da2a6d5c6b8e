"""Procedural floor and wall textures, so every room looks different without asset files.

Each texture is a deterministic function of its name and parameters; the PNGs are written
once into a cache folder and reused (PyBullet loads textures from files only).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

SIZE_PX = 256
Rgb = tuple[int, int, int]


def _noise(rng: np.random.Generator, scale_px: int, size_px: int = SIZE_PX) -> np.ndarray:
    """Smooth value noise in [0, 1]: random coarse grid, bicubic upsampled."""
    coarse = rng.random((max(size_px // scale_px, 2),) * 2).astype(np.float32)
    return cv2.resize(coarse, (size_px, size_px), interpolation=cv2.INTER_CUBIC).clip(0, 1)


def _tint(gray: np.ndarray, rgb: Rgb, spread: float) -> np.ndarray:
    """Colour a [0, 1] pattern around a base colour; spread is the +- brightness range."""
    gain = 1.0 + spread * (gray[..., None] - 0.5) * 2.0
    return (np.array(rgb, np.float32)[None, None, :] * gain).clip(0, 255)


def carpet(rng: np.random.Generator, rgb: Rgb) -> np.ndarray:
    fine = rng.random((SIZE_PX, SIZE_PX)).astype(np.float32)
    return _tint(0.6 * fine + 0.4 * _noise(rng, 32), rgb, 0.25)


def concrete(rng: np.random.Generator, rgb: Rgb) -> np.ndarray:
    stains = _noise(rng, 64) ** 2
    grain = rng.random((SIZE_PX, SIZE_PX)).astype(np.float32)
    img = _tint(0.5 * _noise(rng, 16) + 0.3 * grain + 0.2 * (1 - stains), rgb, 0.3)
    # Expansion joints: concrete slabs have saw cuts.
    img[:2, :] *= 0.55
    img[:, :2] *= 0.55
    return img


def wood_planks(rng: np.random.Generator, rgb: Rgb) -> np.ndarray:
    n_planks = 4
    plank_h = SIZE_PX // n_planks
    rows = []
    for _ in range(n_planks):
        grain = _noise(rng, 8, SIZE_PX)[:plank_h]
        # Stretch the grain along the plank.
        grain = cv2.resize(grain[:, : SIZE_PX // 8], (SIZE_PX, plank_h))
        plank = _tint(grain, rgb, 0.18) * rng.uniform(0.85, 1.1)
        plank[:1] *= 0.5
        rows.append(plank)
    return np.concatenate(rows, axis=0)


def tiles(rng: np.random.Generator, rgb: Rgb, rgb2: Rgb, n_tiles: int = 4) -> np.ndarray:
    tile = SIZE_PX // n_tiles
    yy, xx = np.mgrid[0:SIZE_PX, 0:SIZE_PX]
    checker = ((yy // tile + xx // tile) % 2).astype(np.float32)[..., None]
    img = checker * np.array(rgb, np.float32) + (1 - checker) * np.array(rgb2, np.float32)
    img *= (0.92 + 0.08 * _noise(rng, 16))[..., None]
    grout = (yy % tile < 2) | (xx % tile < 2)
    img[grout] = img[grout] * 0.6
    return img


def paint(rng: np.random.Generator, rgb: Rgb) -> np.ndarray:
    return _tint(0.7 * _noise(rng, 64) + 0.3 * rng.random((SIZE_PX, SIZE_PX)), rgb, 0.06)


def blocks(rng: np.random.Generator, rgb: Rgb) -> np.ndarray:
    """Painted concrete blocks, as on workshop walls."""
    img = _tint(_noise(rng, 16), rgb, 0.12)
    block_h, block_w = SIZE_PX // 8, SIZE_PX // 4
    for row in range(8):
        y = row * block_h
        img[y : y + 2] *= 0.7
        offset = (block_w // 2) * (row % 2)
        for x in range(offset, SIZE_PX, block_w):
            img[y : y + block_h, x : x + 2] *= 0.7
    return img


PATTERNS: dict[str, Callable[..., np.ndarray]] = {
    "carpet": carpet,
    "concrete": concrete,
    "wood_planks": wood_planks,
    "tiles": tiles,
    "paint": paint,
    "blocks": blocks,
}


def cache_dir() -> Path:
    root = os.environ.get("CAMSERVO_CACHE") or os.path.join(tempfile.gettempdir(), "camservo")
    path = Path(root) / "textures"
    path.mkdir(parents=True, exist_ok=True)
    return path


def texture_file(pattern: str, *colours: Rgb, seed: int = 0) -> Path:
    """The PNG for a pattern in the given colours, made on first use."""
    key = f"{pattern}-{colours}-{seed}-{SIZE_PX}"
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    path = cache_dir() / f"{pattern}-{digest}.png"
    if not path.exists():
        rng = np.random.default_rng(seed)
        rgb = PATTERNS[pattern](rng, *colours).clip(0, 255).astype(np.uint8)
        # Write to a temporary name first: two processes may make the same texture at once.
        tmp = path.with_suffix(f".{os.getpid()}.png")
        cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        os.replace(tmp, path)
    return path
