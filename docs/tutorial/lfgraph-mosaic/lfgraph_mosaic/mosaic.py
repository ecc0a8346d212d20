"""The mosaic camera's format: all views tiled row by row in one image (pure numpy)."""

import numpy as np


def split_mosaic(image: np.ndarray, *, views: tuple[int, int]) -> np.ndarray:
    """Cut a ``(H, W, channel)`` mosaic into a ``(u, v, y, x, channel)`` light field.

    Parameters
    ----------
    image : numpy.ndarray
        The mosaic: ``views[0]`` rows of ``views[1]`` tiles, view ``(0, 0)`` top left.
    views : tuple of int, keyword-only
        Number of views along ``u`` (tile rows) and ``v`` (tile columns).

    Returns
    -------
    numpy.ndarray
        ``(views[0], views[1], H / views[0], W / views[1], channel)``, same dtype.

    Raises
    ------
    ValueError
        When the image does not divide into that many equal tiles.
    """
    nu, nv = views
    height, width = image.shape[:2]
    if height % nu or width % nv:
        raise ValueError(f"a {width}×{height} image does not divide into {nv}×{nu} equal views")
    tiles = image.reshape(nu, height // nu, nv, width // nv, image.shape[2])
    return tiles.transpose(0, 2, 1, 3, 4)


def to_unit_range(image: np.ndarray) -> np.ndarray:
    """8- or 16-bit integers → float32 in [0, 1] (linear light, as the camera writes it)."""
    if image.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"expected 8- or 16-bit pixels, got {image.dtype}")
    return image.astype(np.float32) / np.float32(np.iinfo(image.dtype).max)
