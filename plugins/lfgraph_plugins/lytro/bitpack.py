"""Lytro raw payloads: bit unpacking and packing (the metadata side is :mod:`.raw`).

Packings (row-major pixel stream, no row padding):

* **Illum, 10 bit** — every 5 bytes hold 4 pixels: pixel ``k`` (0…3) is
  ``(byte[k] << 2) | ((byte[4] >> 2k) & 3)``. A 7728 × 5368 frame is 51,854,880 bytes.
* **F01, 12 bit** — every 3 bytes hold 2 pixels: ``a = b0 << 4 | b1 >> 4``,
  ``b = (b1 & 0xF) << 8 | b2``. A 3280 × 3280 frame is 16,137,600 bytes.
* **16 bit** — plain ``uint16`` in the endianness the metadata names.
"""

from __future__ import annotations

import numpy as np



def packed_size(n_pixels: int, bits: int) -> int:
    """Return the payload size in bytes of ``n_pixels`` pixels packed at ``bits`` bits."""
    if bits == 10:
        return n_pixels * 5 // 4
    if bits == 12:
        return n_pixels * 3 // 2
    if bits == 16:
        return n_pixels * 2
    raise ValueError(f"unsupported raw packing: {bits} bits per pixel (supported: 10, 12, 16)")


def _check_payload(payload, *, width: int, height: int, bits: int, what: str) -> np.ndarray:
    group = {10: 4, 12: 2, 16: 1}.get(bits)
    if group is None:
        raise ValueError(f"{what}: unsupported raw packing: {bits} bits per pixel (supported: 10, 12, 16)")
    if width <= 0 or height <= 0:
        raise ValueError(f"{what}: invalid frame size {width}×{height}")
    n = width * height
    if n % group:
        raise ValueError(f"{what}: {width}×{height} = {n} pixels is not a multiple of {group}, "
                         f"as the {bits}-bit packing needs")
    expected = packed_size(n, bits)
    buf = np.frombuffer(payload, dtype=np.uint8)
    if buf.size != expected:
        raise ValueError(f"{what}: payload is {buf.size:,} bytes but a {width}×{height} frame packed at "
                         f"{bits} bits needs {expected:,} bytes")
    return buf


def unpack_10bit(payload, *, width: int, height: int, what: str = "raw payload") -> np.ndarray:
    """Unpack an Illum 10-bit payload (5 bytes → 4 pixels) to a ``(height, width)`` uint16 array.

    Parameters
    ----------
    payload : bytes-like
        Exactly ``width·height·5/4`` bytes.
    width, height : int, keyword-only
        Frame size in pixels.
    what : str, keyword-only
        Name used in error messages (e.g. the file).

    Raises
    ------
    ValueError
        When the payload size does not match, giving expected and actual bytes.
    """
    b = _check_payload(payload, width=width, height=height, bits=10, what=what).reshape(-1, 5)
    out = np.empty((b.shape[0], 4), dtype=np.uint16)
    np.left_shift(b[:, :4], 2, out=out, dtype=np.uint16)
    lsb = b[:, 4]
    for k in range(4):
        out[:, k] |= (lsb >> (2 * k)) & 3
    return out.reshape(height, width)


def pack_10bit(image: np.ndarray) -> bytes:
    """Pack a 2-D array of 10-bit values (0…1023) into the Illum 10-bit payload."""
    flat = _check_image(image, bits=10, group=4).reshape(-1, 4)
    out = np.empty((flat.shape[0], 5), dtype=np.uint8)
    out[:, :4] = flat >> 2
    low = flat & 3
    out[:, 4] = low[:, 0] | (low[:, 1] << 2) | (low[:, 2] << 4) | (low[:, 3] << 6)
    return out.tobytes()


def unpack_12bit(payload, *, width: int, height: int, what: str = "raw payload") -> np.ndarray:
    """Unpack an F01 12-bit payload (3 bytes → 2 pixels) to a ``(height, width)`` uint16 array.

    The parameters (the payload is ``width·height·3/2`` bytes) and the ``ValueError`` on a
    payload of the wrong size are those of :func:`unpack_10bit`.
    """
    b = _check_payload(payload, width=width, height=height, bits=12, what=what).reshape(-1, 3)
    out = np.empty((b.shape[0], 2), dtype=np.uint16)
    b1 = b[:, 1]
    np.left_shift(b[:, 0], 4, out=out[:, 0], dtype=np.uint16)
    out[:, 0] |= b1 >> 4
    np.left_shift(b1 & 0xF, 8, out=out[:, 1], dtype=np.uint16)
    out[:, 1] |= b[:, 2]
    return out.reshape(height, width)


def pack_12bit(image: np.ndarray) -> bytes:
    """Pack a 2-D array of 12-bit values (0…4095) into the F01 12-bit payload."""
    flat = _check_image(image, bits=12, group=2).reshape(-1, 2)
    a, c = flat[:, 0], flat[:, 1]
    out = np.empty((flat.shape[0], 3), dtype=np.uint8)
    out[:, 0] = a >> 4
    out[:, 1] = ((a & 0xF) << 4) | (c >> 8)
    out[:, 2] = c & 0xFF
    return out.tobytes()


def unpack_raw(payload, *, width: int, height: int, bits: int, endianness: str = "little",
               what: str = "raw payload") -> np.ndarray:
    """Unpack a raw payload of 10, 12 or 16 bits per pixel to ``(height, width)`` uint16."""
    if bits == 10:
        return unpack_10bit(payload, width=width, height=height, what=what)
    if bits == 12:
        return unpack_12bit(payload, width=width, height=height, what=what)
    buf = _check_payload(payload, width=width, height=height, bits=bits, what=what)
    dtype = "<u2" if endianness == "little" else ">u2"
    return buf.view(dtype).astype(np.uint16).reshape(height, width)


def pack_raw(image: np.ndarray, *, bits: int, endianness: str = "little") -> bytes:
    """Pack a 2-D integer array at 10, 12 or 16 bits per pixel (inverse of :func:`unpack_raw`)."""
    if bits == 10:
        return pack_10bit(image)
    if bits == 12:
        return pack_12bit(image)
    flat = _check_image(image, bits=bits, group=1)
    return flat.astype("<u2" if endianness == "little" else ">u2").tobytes()


def _check_image(image: np.ndarray, *, bits: int, group: int) -> np.ndarray:
    if bits not in (10, 12, 16):
        raise ValueError(f"unsupported raw packing: {bits} bits per pixel (supported: 10, 12, 16)")
    image = np.asarray(image)
    if image.ndim != 2:
        raise ValueError(f"a raw frame must be 2-D (rows, cols), got shape {image.shape}")
    if image.dtype.kind not in "ui":
        raise ValueError(f"a raw frame must hold integers, got dtype {image.dtype}")
    if image.size % group:
        raise ValueError(f"{image.shape[0]}×{image.shape[1]} = {image.size} pixels is not a multiple of "
                         f"{group}, as the {bits}-bit packing needs")
    if image.size and (int(image.min()) < 0 or int(image.max()) >= 1 << bits):
        raise ValueError(f"raw values span {int(image.min())}…{int(image.max())}, outside the "
                         f"{bits}-bit range 0…{(1 << bits) - 1}")
    return image.astype(np.uint16).reshape(-1)
