"""Headless pictures without any dependency: an orthographic point splatter and a triangle
rasteriser in numpy (z-buffer, Lambert shading), a sequential palette for errors, a 3x5 bitmap
font for labels and a zlib PNG writer. Milliseconds per picture, so every case gets one."""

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


BACK = np.array([0.45, 0.35, 0.75])  # the colour of a triangle seen from behind


def rasterise(vertices, faces, colors, view, size=(320, 240), edges=None, max_pixels=4_000_000):
    """RGB image (H, W, 3) uint8 of triangles, orthographic along ``view`` (see view_of),
    z-buffered, each flat-shaded by its own normal (Lambert, a fixed light beside the camera).
    A triangle seen from behind is drawn in BACK, so that a patch oriented against the mesh
    shows. colors: (F, 3) in [0, 1]. edges: (F,) bool, triangles whose edges are drawn dark
    (one pixel wide), to show the triangulation."""
    w, h = size
    img = np.tile(BACKGROUND, (h, w, 1))
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    if len(faces) == 0:
        return img
    c, d, r, u = view["centre"], view["forward"], view["right"], view["up"]
    x = np.asarray(vertices, float) - c
    scale = w / (2 * view["half_width"])
    px, py, depth = x @ r * scale + w / 2, h / 2 - x @ u * scale, x @ d
    t = x[faces]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    front = (n @ d) < 0
    light = -d + 0.5 * r + 0.6 * u
    light /= np.linalg.norm(light)
    shade = 0.3 + 0.7 * np.abs(n @ light)
    col = np.where(front[:, None], np.asarray(colors, float), BACK) * shade[:, None]
    col = np.clip(col, 0, 1)
    fx, fy, fz = px[faces], py[faces], depth[faces]
    x0, x1 = np.floor(fx.min(1)).astype(int), np.ceil(fx.max(1)).astype(int)
    y0, y1 = np.floor(fy.min(1)).astype(int), np.ceil(fy.max(1)).astype(int)
    x0, y0 = np.maximum(x0, 0), np.maximum(y0, 0)
    x1, y1 = np.minimum(x1, w - 1), np.minimum(y1, h - 1)
    on = (x1 >= x0) & (y1 >= y0)
    ids = np.flatnonzero(on)
    bw, bh = x1[ids] - x0[ids] + 1, y1[ids] - y0[ids] + 1
    count = bw * bh
    keep = np.cumsum(count) <= max_pixels  # a bound on the work (triangles past it are not drawn)
    ids, bw, bh, count = ids[keep], bw[keep], bh[keep], count[keep]
    if len(ids) == 0:
        return img
    tri = np.repeat(ids, count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    qx = x0[tri] + k % np.repeat(bw, count) + 0.5
    qy = y0[tri] + k // np.repeat(bw, count) + 0.5
    ax, ay, bx, by, cx, cy = fx[tri, 0], fy[tri, 0], fx[tri, 1], fy[tri, 1], fx[tri, 2], fy[tri, 2]
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    with np.errstate(divide="ignore", invalid="ignore"):
        w0 = ((bx - qx) * (cy - qy) - (by - qy) * (cx - qx)) / area
        w1 = ((cx - qx) * (ay - qy) - (cy - qy) * (ax - qx)) / area
    w2 = 1.0 - w0 - w1
    inside = np.isfinite(w0) & (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
    z = w0 * fz[tri, 0] + w1 * fz[tri, 1] + w2 * fz[tri, 2]
    pix = (qy - 0.5).astype(int) * w + (qx - 0.5).astype(int)
    edge = np.zeros(len(tri), bool)
    if edges is not None:
        # distance to the nearest edge in pixels: barycentric weight times the opposite height
        with np.errstate(divide="ignore", invalid="ignore"):
            la = np.hypot(cx - bx, cy - by)
            lb = np.hypot(ax - cx, ay - cy)
            lc = np.hypot(bx - ax, by - ay)
            dist = np.minimum(np.minimum(w0 * np.abs(area) / la, w1 * np.abs(area) / lb), w2 * np.abs(area) / lc)
        edge = np.asarray(edges, bool)[tri] & (dist < 0.7)
    pix, z, tri, edge = pix[inside], z[inside], tri[inside], edge[inside]
    order = np.lexsort((z, pix))
    pix, tri, edge = pix[order], tri[order], edge[order]
    first = np.ones(len(pix), bool)
    first[1:] = pix[1:] != pix[:-1]
    out = col[tri[first]] * np.where(edge[first], 0.45, 1.0)[:, None]
    img.reshape(-1, 3)[pix[first]] = (out * 255).astype(np.uint8)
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
