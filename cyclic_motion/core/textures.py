"""Procedural textures for synthetic footage, from a seeded generator (numpy + scipy only).

Texture is what makes image motion visible to the tracker's likelihood, so
every texture has structure at several scales (blobs, stripes or tiles, fine
noise), and each limb has its own hue so that limbs can be told apart.
"""

import colorsys

import numpy as np
from scipy.ndimage import gaussian_filter

_GOLDEN_RATIO = 0.618033988749895


def _noise(rng, size, sigma):
    n = gaussian_filter(rng.standard_normal((size, size)), sigma, mode="wrap")
    return (n - n.mean()) / (n.std() + 1e-12)


def _hsv(h, s, v):
    return np.array(colorsys.hsv_to_rgb(h % 1.0, s, v))


def limb_texture(rng, index, size=128):
    """A texture for limb ``index``: its own hue, stripes and blobs.

    Parameters
    ----------
    rng : numpy.random.Generator
    index : int
        Limb index; hues are spread by the golden ratio so neighbours differ.
    size : int

    Returns
    -------
    ndarray, shape (size, size, 3)
        float32 RGB in [0, 1]; rows from the top (image order).
    """
    hue = index * _GOLDEN_RATIO + rng.uniform(-0.05, 0.05)
    a, b = _hsv(hue, 0.75, 0.85), _hsv(hue + 0.5, 0.6, 0.35)
    y, x = np.mgrid[0:size, 0:size] / size
    # Stripes across the limb (along v) and around it (along u), with a random count each.
    stripes = np.sin(2 * np.pi * (rng.integers(3, 7) * x + rng.uniform())) * np.sin(
        2 * np.pi * (rng.integers(2, 5) * y + rng.uniform()))
    mix = 0.5 + 0.35 * np.sign(stripes) * np.abs(stripes) ** 0.5 + 0.25 * _noise(rng, size, size / 16)
    img = a * np.clip(mix, 0, 1)[..., None] + b * (1 - np.clip(mix, 0, 1))[..., None]
    img *= (1 + 0.08 * _noise(rng, size, 1.0))[..., None]
    return np.clip(img, 0, 1).astype(np.float32)


def clutter_texture(rng, size=128, kind="wall"):
    """A background texture: ``"wall"`` (posters and stains), ``"floor"`` (tiles) or ``"object"``.

    Parameters
    ----------
    rng : numpy.random.Generator
    size : int
    kind : {"wall", "floor", "object"}

    Returns
    -------
    ndarray, shape (size, size, 3)
        float32 RGB in [0, 1].
    """
    base = _hsv(rng.uniform(), rng.uniform(0.1, 0.35), rng.uniform(0.45, 0.75))
    img = np.broadcast_to(base, (size, size, 3)).copy()
    img *= (1 + 0.18 * _noise(rng, size, size / 24))[..., None]
    if kind == "floor":
        y, x = np.mgrid[0:size, 0:size]
        n = int(rng.integers(4, 9))
        tile = ((x * n // size) + (y * n // size)) % 2
        img *= (0.75 + 0.35 * tile)[..., None]
        grout = ((x * n) % size < 2) | ((y * n) % size < 2)
        img[grout] *= 0.4
    else:
        for _ in range(int(rng.integers(4, 12) if kind == "wall" else rng.integers(2, 6))):
            h, w = rng.integers(size // 10, size // 3, size=2)
            r, c = rng.integers(0, size - h), rng.integers(0, size - w)
            img[r:r + h, c:c + w] = _hsv(rng.uniform(), rng.uniform(0.4, 0.9), rng.uniform(0.3, 0.95))
    img *= (1 + 0.06 * _noise(rng, size, 1.0))[..., None]
    return np.clip(img, 0, 1).astype(np.float32)


#: Texture kinds of clothed bodies (:mod:`~cyclic_motion.core.outfits`).
OUTFIT_KINDS = ("shirt", "trousers", "dress", "skin", "hair", "shoes", "coat", "knit")


def _streaks(rng, size, along_rows, sigma_long, sigma_short):
    """Noise stretched along one image axis (hair strands, fabric weave)."""
    sig = (sigma_short, sigma_long) if along_rows else (sigma_long, sigma_short)
    n = gaussian_filter(rng.standard_normal((size, size)), sig, mode="wrap")
    return (n - n.mean()) / (n.std() + 1e-12)


def outfit_texture(rng, kind, size=128):
    """A texture of clothing, skin, hair or shoes; repeats seamlessly (the meshes tile it).

    Parameters
    ----------
    rng : numpy.random.Generator
        Colours and patterns differ between seeds.
    kind : {"shirt", "trousers", "dress", "skin", "hair", "shoes", "coat", "knit"}
        ``shirt``: a check of two stripe sets; ``trousers``: twill (diagonal
        weave) in denim blue, khaki or grey; ``dress``: a print of blobs on a
        plain ground; ``skin``: a tone with faint blotches; ``hair``: strands;
        ``shoes``: dark leather with a light sole band; ``coat``: a quilted
        padded fabric (a plain colour, darker seams across); ``knit``: a
        knitted hat's ribs and a contrasting band.
    size : int

    Returns
    -------
    ndarray, shape (size, size, 3)
        float32 RGB in [0, 1]; rows from the top (image order).
    """
    if kind not in OUTFIT_KINDS:
        raise ValueError(f"texture kind must be one of {OUTFIT_KINDS}, got {kind!r}")
    y, x = np.mgrid[0:size, 0:size] / size
    if kind == "shirt":
        a = _hsv(rng.uniform(), rng.uniform(0.5, 0.8), rng.uniform(0.55, 0.85))
        b = _hsv(rng.uniform(), rng.uniform(0.2, 0.6), rng.uniform(0.15, 0.45))
        n = rng.integers(2, 5)
        bands = ((np.sin(2 * np.pi * n * x) > 0.3).astype(float) + (np.sin(2 * np.pi * n * y) > 0.3)) / 2
        img = a * (1 - bands)[..., None] + b * bands[..., None]
        img *= (1 + 0.06 * _noise(rng, size, 1.0))[..., None]
    elif kind == "trousers":
        base = [_hsv(0.6, 0.6, 0.45), _hsv(0.1, 0.35, 0.6), _hsv(0.0, 0.0, 0.35)][rng.integers(3)]
        twill = np.sin(2 * np.pi * 24 * (x + y))
        img = base * (1 + 0.12 * twill + 0.12 * _noise(rng, size, size / 20) + 0.05 * _noise(rng, size, 1.0))[
            ..., None]
    elif kind == "dress":
        ground = _hsv(rng.uniform(), rng.uniform(0.4, 0.8), rng.uniform(0.4, 0.8))
        spot = _hsv(rng.uniform(), rng.uniform(0.1, 0.5), rng.uniform(0.75, 1.0))
        blobs = _noise(rng, size, size / 28) > 0.9
        img = np.where(blobs[..., None], spot, ground) * (1 + 0.05 * _noise(rng, size, 1.0))[..., None]
    elif kind == "skin":
        tone = _hsv(rng.uniform(0.04, 0.09), rng.uniform(0.3, 0.6), rng.uniform(0.35, 0.9))
        img = tone * (1 + 0.05 * _noise(rng, size, size / 10) + 0.02 * _noise(rng, size, 1.0))[..., None]
    elif kind == "hair":
        tone = _hsv(rng.uniform(0.05, 0.11), rng.uniform(0.3, 0.8), rng.uniform(0.08, 0.6))
        img = tone * (1 + 0.35 * _streaks(rng, size, True, 8.0, 0.7))[..., None]
    elif kind == "coat":
        base = _hsv(rng.uniform(), rng.uniform(0.3, 0.8), rng.uniform(0.15, 0.6))
        seams = np.abs(np.sin(np.pi * rng.integers(3, 6) * y)) ** 0.5   # dark at each seam, full between
        img = base * (0.55 + 0.45 * seams + 0.04 * _noise(rng, size, 1.0))[..., None]
    elif kind == "knit":
        wool = _hsv(rng.uniform(), rng.uniform(0.4, 0.9), rng.uniform(0.3, 0.9))
        band = _hsv(rng.uniform(), rng.uniform(0.0, 0.4), rng.uniform(0.7, 1.0))
        ribs = np.sin(2 * np.pi * 16 * x)
        img = wool * (1 + 0.15 * ribs + 0.08 * _streaks(rng, size, True, 3.0, 0.7))[..., None]
        img = np.where((y > 0.8)[..., None], band, img)
    else:  # shoes
        leather = _hsv(rng.uniform(), rng.uniform(0.0, 0.5), rng.uniform(0.1, 0.35))
        sole = _hsv(0.1, 0.05, 0.85)
        img = leather * (1 + 0.15 * _noise(rng, size, 2.0))[..., None]
        img = np.where((np.abs(np.sin(np.pi * x)) < 0.25)[..., None], sole, img)
    return np.clip(img, 0, 1).astype(np.float32)
