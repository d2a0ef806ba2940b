"""Headless pictures without any dependency: an orthographic point splatter in numpy (z-buffer,
back-face culling, Lambert shading from the normals), a sequential palette for errors, a 3x5
bitmap font for labels and a zlib PNG writer. Milliseconds per picture, so every case gets one."""

from __future__ import annotations

import struct
import zlib

import numpy as np

BACKGROUND = np.array([250, 250, 250], np.uint8)
GREY = np.array([0.72, 0.72, 0.74])
ORANGE = np.array([0.95, 0.55, 0.15])
# viridis at 0, .25, .5, .75, 1
_VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]],
                    float) / 255.0


def palette(t: np.ndarray) -> np.ndarray:
    """Sequential (viridis-like) colours for t in [0, 1] (clipped)."""
    t = np.clip(np.nan_to_num(np.asarray(t, float), nan=1.0), 0, 1) * (len(_VIRIDIS) - 1)
    i = np.minimum(t.astype(int), len(_VIRIDIS) - 2)
    f = (t - i)[:, None]
    return _VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f


def view_of(centre, normal, half_width):
    """A camera looking at ``centre`` against ``normal`` (from outside the surface)."""
    d = -np.asarray(normal, float)
    d /= np.linalg.norm(d)
    up = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    right = np.cross(d, up)
    right /= np.linalg.norm(right)
    up = np.cross(right, d)
    return {"centre": np.asarray(centre, float), "forward": d, "right": right, "up": up,
            "half_width": float(half_width)}


def splat(points, normals, colors, view, size=(320, 240), radius_px=2.0):
    """RGB image (H, W, 3) uint8 of the points as shaded discs."""
    w, h = size
    img = np.tile(BACKGROUND, (h, w, 1))
    if len(points) == 0:
        return img
    c, d, r, u = view["centre"], view["forward"], view["right"], view["up"]
    x = np.asarray(points, float) - c
    n = np.asarray(normals, float)
    facing = (n @ d) < 0.05  # back-face culling: keep points whose normal faces the camera
    scale = w / (2 * view["half_width"])
    px = x @ r * scale + w / 2
    py = h / 2 - x @ u * scale
    depth = x @ d
    light = -d + 0.5 * r + 0.6 * u
    light /= np.linalg.norm(light)
    shade = 0.3 + 0.7 * np.clip(n @ light, 0, 1)
    col = np.clip(np.asarray(colors, float) * shade[:, None], 0, 1)
    keep = facing & (px > -radius_px) & (px < w + radius_px) & (py > -radius_px) & (py < h + radius_px)
    px, py, depth, col = px[keep], py[keep], depth[keep], col[keep]
    rr = int(np.ceil(radius_px))
    offs = [(dx, dy) for dx in range(-rr, rr + 1) for dy in range(-rr, rr + 1)
            if dx * dx + dy * dy <= radius_px * radius_px + 0.25]
    ix = np.concatenate([np.round(px).astype(int) + dx for dx, _ in offs])
    iy = np.concatenate([np.round(py).astype(int) + dy for _, dy in offs])
    dz = np.tile(depth, len(offs))
    k = np.tile(np.arange(len(px)), len(offs))
    ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    ix, iy, dz, k = ix[ok], iy[ok], dz[ok], k[ok]
    pix = iy * w + ix
    order = np.lexsort((dz, pix))
    pix, k = pix[order], k[order]
    first = np.ones(len(pix), bool)
    first[1:] = pix[1:] != pix[:-1]
    flat = img.reshape(-1, 3)
    flat[pix[first]] = (col[k[first]] * 255).astype(np.uint8)
    return img


# ---------------------------------------------------------------------------- text
_FONT = {
    "A": "010101111101101", "B": "110101110101110", "C": "011100100100011", "D": "110101101101110",
    "E": "111100110100111", "F": "111100110100100", "G": "011100101101011", "H": "101101111101101",
    "I": "111010010010111", "J": "001001001101010", "K": "101101110101101", "L": "100100100100111",
    "M": "101111111101101", "N": "110101101101101", "O": "010101101101010", "P": "110101110100100",
    "Q": "010101101011001", "R": "110101110101101", "S": "011100010001110", "T": "111010010010010",
    "U": "101101101101111", "V": "101101101101010", "W": "101101111111101", "X": "101101010101101",
    "Y": "101101010010010", "Z": "111001010100111", "0": "111101101101111", "1": "010110010010111",
    "2": "110001010100111", "3": "110001010001110", "4": "101101111001001", "5": "111100110001110",
    "6": "011100111101111", "7": "111001010010010", "8": "111101111101111", "9": "111101111001110",
    "-": "000000111000000", ".": "000000000000010", ":": "000010000010000", "=": "000111000111000",
    "/": "001001010100100", "(": "010100100100010", ")": "010001001001010", "+": "000010111010000",
    " ": "000000000000000", "_": "000000000000111", ",": "000000000010100", "%": "101001010100101",
}


def text(img, s, x, y, scale=2, color=(30, 30, 30)):
    """Draws ``s`` (upper-cased) with the 3x5 font, top-left at (x, y)."""
    h, w = img.shape[:2]
    for ch in s.upper():
        g = _FONT.get(ch, _FONT[" "])
        for i, bit in enumerate(g):
            if bit == "1":
                gy, gx = divmod(i, 3)
                y0, x0 = y + gy * scale, x + gx * scale
                if 0 <= x0 and x0 + scale <= w and 0 <= y0 and y0 + scale <= h:
                    img[y0:y0 + scale, x0:x0 + scale] = color
        x += 4 * scale
    return img


def colorbar(width, height, lo_label, hi_label):
    img = np.tile(BACKGROUND, (height, width, 1))
    bar = (palette(np.linspace(0, 1, width - 20)) * 255).astype(np.uint8)
    img[height // 2 - 10:height // 2 + 10, 10:width - 10] = bar[None]
    text(img, lo_label, 10, height // 2 + 16)
    text(img, hi_label, max(10, width - 10 - 8 * len(hi_label)), height // 2 + 16)
    return img


# ---------------------------------------------------------------------------- files
def write_png(path, img: np.ndarray):
    img = np.ascontiguousarray(img, dtype=np.uint8)
    h, w = img.shape[:2]
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    with open(path, "wb") as fh:
        fh.write(b"\x89PNG\r\n\x1a\n")
        fh.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        fh.write(chunk(b"IDAT", zlib.compress(raw, 6)))
        fh.write(chunk(b"IEND", b""))


def labelled(img, label):
    img = img.copy()
    text(img, label, 6, 6)
    return img


def sheet(tiles: list[list[np.ndarray]], pad=4) -> np.ndarray:
    """Grid of equally sized tiles (rows may be shorter; gaps stay background)."""
    th, tw = tiles[0][0].shape[:2]
    cols = max(len(r) for r in tiles)
    out = np.full((len(tiles) * (th + pad) + pad, cols * (tw + pad) + pad, 3), 255, np.uint8)
    for i, row in enumerate(tiles):
        for j, t in enumerate(row):
            y, x = pad + i * (th + pad), pad + j * (tw + pad)
            out[y:y + th, x:x + tw] = t
    return out
