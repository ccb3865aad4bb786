"""Numba ray caster: one DDA ray per image column through the scene grid, painted front to back.

Per column the ray walks the 10 cm cells. Each cell it crosses contributes a horizontal surface
(floor, or the top of a furniture block) between its entry and exit distance; stepping onto a taller
cell draws that block's vertical side; a wall cell ends the ray with a full-height textured wall and
the ceiling above it. Rows are filled bottom-up with an occlusion bound, so a low block hides only
the part of the wall behind it that it really covers, and the agent sees over furniture. Distances
are perpendicular (z-buffer) distances, which is also what `render_depth` returns, like Habitat's
depth sensor. Shading: x-facing and y-facing surfaces get different brightness, and everything
fades with distance.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ignav.errors import IgnavError
from ignav.sim.scenes import FURNITURE, WALL, WALL_HEIGHT, Scene

FOG = 0.09  # brightness = 1 / (1 + FOG * distance)
CEILING_SHADE = 0.95  # the ceiling's brightness before fog (walls: 1.0 x-facing, 0.8 y-facing)


@numba.njit(cache=True, fastmath=True)
def _frac(v):
    return v - math.floor(v)


@numba.njit(cache=True, fastmath=True)
def _wall_pattern(tex, z, u_stripe, u_brick0, u_brick1, u_check):
    """Pattern bit (0 base colour, 1 pattern colour) of wall texture `tex` at height z.

    The along-wall coordinate is constant in an image column, so its part of each pattern comes
    in precomputed per column (`u_*`); only the height varies per pixel.
    """
    if tex == 1:  # vertical stripes
        return u_stripe
    if tex == 2:  # wainscot with a rail
        return 1 if z < 0.92 else 0
    if tex == 3:  # bricks, odd rows offset by half a brick
        row = math.floor(z * 4.0)
        if z * 4.0 - row < 0.1:
            return 1
        return u_brick1 if (row & 1) == 1 else u_brick0
    if tex == 4:  # large checker
        return (u_check + math.floor(z * 2.0)) & 1
    if tex == 5:  # horizontal bands
        return 1 if _frac(z * 5.0) < 0.5 else 0
    return 0


@numba.njit(cache=True, fastmath=True)
def _fill(rgb, c, r0, r1, cr, cg, cb):
    for r in range(r0, r1):
        rgb[r, c, 0] = cr
        rgb[r, c, 1] = cg
        rgb[r, c, 2] = cb


@numba.njit(cache=True, fastmath=True)
def _wall_column(
    rgb, c, r0, r1, tex, z, dz, u_stripe, u_brick0, u_brick1, u_check, b0r, b0g, b0b, b1r, b1g, b1b
):
    """Paint wall rows r0..r1-1 of column c; z is the height at row r0, falling by dz per row.

    The texture is fixed for the column, so it is dispatched once here rather than per pixel,
    and the textures that are constant in height become plain fills.
    """
    if tex == 0 or (tex == 1 and u_stripe == 0):
        _fill(rgb, c, r0, r1, b0r, b0g, b0b)
        return
    if tex == 1:
        _fill(rgb, c, r0, r1, b1r, b1g, b1b)
        return
    if tex == 2:  # wainscot: pattern colour below the rail height
        split = min(max(r0 + math.floor((z - 0.92) / dz) + 1, r0), r1) if dz > 0 else r0
        _fill(rgb, c, r0, split, b0r, b0g, b0b)
        _fill(rgb, c, split, r1, b1r, b1g, b1b)
        return
    for r in range(r0, r1):
        a = _wall_pattern(tex, z, u_stripe, u_brick0, u_brick1, u_check)
        if a == 1:
            rgb[r, c, 0] = b1r
            rgb[r, c, 1] = b1g
            rgb[r, c, 2] = b1b
        else:
            rgb[r, c, 0] = b0r
            rgb[r, c, 1] = b0g
            rgb[r, c, 2] = b0b
        z -= dz


@numba.njit(cache=True, fastmath=True)
def _floor_pattern(tex, x, y):
    """Pattern bit of floor texture `tex` at world (x, y)."""
    if tex == 0:  # checker tiles
        return (math.floor(x * 2.0) + math.floor(y * 2.0)) & 1
    if tex == 1:  # planks along x, staggered
        row = math.floor(y * 5.0)
        if y * 5.0 - row < 0.08 or _frac((x + 0.37 * row) * (1.0 / 1.2)) < 0.02:
            return 1
        return 0
    if tex == 2:  # tiles with grout lines
        return 1 if (_frac(x * (1.0 / 0.6)) < 0.06 or _frac(y * (1.0 / 0.6)) < 0.06) else 0
    # diamond checker
    return (math.floor((x + y) * 2.5) + math.floor((x - y) * 2.5)) & 1


@numba.njit(cache=True, fastmath=True)
def _put(rgb, r, c, vr, vg, vb):
    """Write one pixel from 0..255-scaled floats (saturating)."""
    rgb[r, c, 0] = np.uint8(vr) if vr < 255.0 else np.uint8(255)
    rgb[r, c, 1] = np.uint8(vg) if vg < 255.0 else np.uint8(255)
    rgb[r, c, 2] = np.uint8(vb) if vb < 255.0 else np.uint8(255)


@numba.njit(cache=True, fastmath=True)
def _u8(v):
    return np.uint8(v) if v < 255.0 else np.uint8(255)


@numba.njit(cache=True, fastmath=True)
def _surface(
    rgb, depth, want_rgb, want_depth, c, r_top, r_bot, furn_i, room_i, px, py, rdx, rdy, k,
    floor_tex, floor_lut, floor_t, furn_col, row_inv,
):  # fmt: skip
    """Paint rows r_top..r_bot-1 of column c with the floor of room_i or the top of block furn_i."""
    if furn_i < 0:
        ft = floor_tex[room_i]
        for r in range(r_top, r_bot):
            t = floor_t[r]
            if want_rgb:
                a = _floor_pattern(ft, px + rdx * t, py + rdy * t)
                rgb[r, c, 0] = floor_lut[room_i, a, r, 0]
                rgb[r, c, 1] = floor_lut[room_i, a, r, 1]
                rgb[r, c, 2] = floor_lut[room_i, a, r, 2]
            if want_depth:
                depth[r, c] = t
    else:
        for r in range(r_top, r_bot):
            t = k * row_inv[r]
            if want_rgb:
                sh = 1.1 / (1.0 + FOG * t)
                _put(
                    rgb,
                    r,
                    c,
                    furn_col[furn_i, 0] * sh,
                    furn_col[furn_i, 1] * sh,
                    furn_col[furn_i, 2] * sh,
                )
            if want_depth:
                depth[r, c] = t


@numba.njit(cache=True, fastmath=True)
def render_kernel(
    kind, surf, height, room, furn, pic,
    wall_tex, wall_col, floor_tex, floor_lut, ceil_lut, furn_col,
    pic_u0, pic_len, pic_z0, pic_z1, pic_pattern, pic_col, cell,
    row_inv, floor_t, ceil_t,
    px, py, heading, tan_half, cam_h, rgb, depth, want_rgb, want_depth,
):  # fmt: skip
    """Fill `rgb` [H,W,3] uint8 and/or `depth` [H,W] float32 for a camera at (px, py, heading).

    Colour tables come scaled to 0..255; `row_inv[r] = 1 / (r + 0.5 - H/2)`. On the flat floor and
    ceiling a pixel's distance (`floor_t`, `ceil_t`) and hence its shaded colour (`floor_lut`
    [room, pattern bit, row, rgb], `ceil_lut` [room, row, rgb]) depend only on its row, so the
    renderer precomputes them. Runs of cells with the same surface (same room floor, same block)
    are painted as one span, so a cell step costs only the DDA update and a few loads.
    """
    H, W = depth.shape[0], depth.shape[1]
    if want_rgb:
        H, W = rgb.shape[0], rgb.shape[1]
    ny, nx = kind.shape
    dirx, diry = math.cos(heading), math.sin(heading)
    rightx, righty = diry, -dirx
    f = 0.5 * W / tan_half
    inv_f = 1.0 / f
    hz = 0.5 * H
    top_k = (WALL_HEIGHT - cam_h) * f
    inv_cell = 1.0 / cell
    # Surface runs of the current column (end distance, room) so the ceiling can be coloured by
    # the room it is above without a grid lookup per pixel.
    run_end = np.empty(nx + ny + 4)
    run_room = np.empty(nx + ny + 4, np.int64)
    for c in range(W):
        s = (2.0 * (c + 0.5) / W - 1.0) * tan_half
        rdx = dirx + rightx * s
        rdy = diry + righty * s
        mx = int(px * inv_cell)
        my = int(py * inv_cell)
        if rdx > 0.0:
            stx, sdx, ddx = 1, ((mx + 1) * cell - px) / rdx, cell / rdx
        elif rdx < 0.0:
            stx, sdx, ddx = -1, (px - mx * cell) / -rdx, -cell / rdx
        else:
            stx, sdx, ddx = 0, 1e30, 1e30
        if rdy > 0.0:
            sty, sdy, ddy = 1, ((my + 1) * cell - py) / rdy, cell / rdy
        elif rdy < 0.0:
            sty, sdy, ddy = -1, (py - my * cell) / -rdy, -cell / rdy
        else:
            sty, sdy, ddy = 0, 1e30, 1e30
        lo = H  # rows lo..H-1 of this column are already painted (bottom-up occlusion bound)
        seg_t = 0.0  # where the current surface run started
        cur_h = 0.0
        cur_room = max(room[my, mx], 0) if 0 <= my < ny and 0 <= mx < nx else 0
        cur_furn = -1
        cur_sid = surf[my, mx] if 0 <= my < ny and 0 <= mx < nx else -1
        n_runs = 0
        for _ in range(nx + ny + 2):
            if sdx < sdy:
                t_out = sdx
                sdx += ddx
                mx += stx
                side = 0
            else:
                t_out = sdy
                sdy += ddy
                my += sty
                side = 1
            inside = 0 <= mx < nx and 0 <= my < ny
            if inside:
                sid = surf[my, mx]
                if sid == cur_sid:
                    continue  # same surface (room floor or block): extend the run
                kd = kind[my, mx]
                fu = furn[my, mx]
                rr = room[my, mx]
            # The run of the current surface ends at t_out: paint it (floor or block top).
            run_end[n_runs] = t_out
            run_room[n_runs] = cur_room
            n_runs += 1
            if lo > 0 and t_out > 1e-9:
                k = (cam_h - cur_h) * f
                r_top = max(math.ceil(hz + k / t_out - 0.5), 0)
                r_bot = lo if seg_t <= 0.0 else min(lo, math.ceil(hz + k / seg_t - 0.5))
                if r_top < r_bot:
                    _surface(
                        rgb, depth, want_rgb, want_depth, c, r_top, r_bot, cur_furn, cur_room, px, py,
                        rdx, rdy, k, floor_tex, floor_lut, floor_t, furn_col, row_inv,
                    )  # fmt: skip
                if r_top < lo:
                    lo = r_top
            if not inside:
                break
            if kd == WALL:
                t = max(t_out, 1e-6)
                r_wt = max(math.ceil(hz - top_k / t - 0.5), 0)
                r_wb = min(lo, math.ceil(hz + cam_h * f / t - 0.5))
                if side == 0:
                    u = py + rdy * t
                    face = 0 if stx > 0 else 1
                    side_shade = 1.0
                else:
                    u = px + rdx * t
                    face = 2 if sty > 0 else 3
                    side_shade = 0.8
                p = pic[my, mx, face]
                wsh = side_shade / (1.0 + FOG * t)
                tex = wall_tex[cur_room]
                # The along-wall coordinate is fixed in a column: shade both colours once.
                b0r = _u8(wall_col[cur_room, 0, 0] * wsh)
                b0g = _u8(wall_col[cur_room, 0, 1] * wsh)
                b0b = _u8(wall_col[cur_room, 0, 2] * wsh)
                b1r = _u8(wall_col[cur_room, 1, 0] * wsh)
                b1g = _u8(wall_col[cur_room, 1, 1] * wsh)
                b1b = _u8(wall_col[cur_room, 1, 2] * wsh)
                u_stripe = 1 if _frac(u * (1.0 / 0.3)) < 0.5 else 0
                u_brick0 = 1 if _frac(u * 2.0) < 0.05 else 0
                u_brick1 = 1 if _frac(u * 2.0 + 0.5) < 0.05 else 0
                u_check = math.floor(u * 2.0) & 1
                dz = t * inv_f
                if want_depth:
                    for r in range(r_wt, r_wb):
                        depth[r, c] = t
                if want_rgb:
                    _wall_column(
                        rgb, c, r_wt, r_wb, tex, cam_h - (r_wt + 0.5 - hz) * dz, dz,
                        u_stripe, u_brick0, u_brick1, u_check, b0r, b0g, b0b, b1r, b1g, b1b,
                    )  # fmt: skip
                    if p >= 0:
                        # The picture's rows only: pixel centres with z in [z0, z1].
                        q = f / t
                        ra = max(r_wt, math.ceil(hz + (cam_h - pic_z1[p]) * q - 0.5))
                        rb = min(r_wb, math.floor(hz + (cam_h - pic_z0[p]) * q - 0.5) + 1)
                        uu = (u - pic_u0[p]) / pic_len[p]
                        span = pic_z1[p] - pic_z0[p]
                        for r in range(ra, rb):
                            vv = (cam_h - (r + 0.5 - hz) * dz - pic_z0[p]) / span
                            k = _picture_colour(pic_pattern[p], uu, vv)
                            _put(
                                rgb,
                                r,
                                c,
                                pic_col[p, k, 0] * wsh,
                                pic_col[p, k, 1] * wsh,
                                pic_col[p, k, 2] * wsh,
                            )
                # Ceiling above the wall top, coloured by the room under each ceiling point: rows
                # go from near to far, so walk the column's runs along with them.
                k = 0
                for r in range(0, r_wt):
                    t = ceil_t[r]
                    if want_depth:
                        depth[r, c] = t
                    if want_rgb:
                        while k < n_runs - 1 and t > run_end[k]:
                            k += 1
                        rc = run_room[k]
                        rgb[r, c, 0] = ceil_lut[rc, r, 0]
                        rgb[r, c, 1] = ceil_lut[rc, r, 1]
                        rgb[r, c, 2] = ceil_lut[rc, r, 2]
                lo = 0
                break
            h2 = height[my, mx]
            if h2 > cur_h and lo > 0 and t_out > 1e-9:
                # Vertical side of a block (or a step up onto a taller one) at t_out.
                r_a = max(math.ceil(hz + (cam_h - h2) * f / t_out - 0.5), 0)
                r_b = min(lo, math.ceil(hz + (cam_h - cur_h) * f / t_out - 0.5))
                sh = (0.85 if side == 0 else 0.7) / (1.0 + FOG * t_out)
                dz = t_out * inv_f
                z = cam_h - (r_a + 0.5 - hz) * dz
                for r in range(r_a, r_b):
                    if want_rgb:
                        e = (
                            sh * 0.75 if h2 - z < 0.04 else sh
                        )  # dark lip so block tops read as edges
                        _put(
                            rgb, r, c, furn_col[fu, 0] * e, furn_col[fu, 1] * e, furn_col[fu, 2] * e
                        )
                    if want_depth:
                        depth[r, c] = t_out
                    z -= dz
                if r_a < lo:
                    lo = r_a
            cur_h = h2
            cur_furn = fu
            cur_sid = sid
            if rr >= 0:
                cur_room = rr
            seg_t = t_out
        # Safety: a ray that left the grid without a wall paints the rest black (never happens in
        # generated scenes, whose border is walled).
        for r in range(0, lo):
            if want_rgb:
                _put(rgb, r, c, 0.0, 0.0, 0.0)
            if want_depth:
                depth[r, c] = np.inf


@numba.njit(cache=True, fastmath=True)
def _picture_colour(pattern, u, v):
    """Which of a picture's three colours (0 frame, 1 background, 2 motif) shows at (u, v)."""
    if u < 0.08 or u > 0.92 or v < 0.08 or v > 0.92:
        return 0
    if pattern == 1:
        return 2 if (u - 0.5) ** 2 + (v - 0.5) ** 2 < 0.08 else 1
    if pattern == 2:
        return 2 if u < 0.5 else 1
    if pattern == 3:
        return 2 if (int(v * 4.0) & 1) == 1 else 1
    if pattern == 4:
        return 2 if u > v else 1
    return 1


def surface_ids(scene: Scene) -> np.ndarray:
    """int32 grid naming each cell's surface: room index (floor), rooms + block index, -1 wall."""
    n_rooms = len(scene.rooms)
    sid = np.where(
        scene.kind == FURNITURE,
        n_rooms + scene.furniture.astype(np.int32),
        scene.room.astype(np.int32),
    )
    return np.ascontiguousarray(np.where(scene.kind == WALL, -1, sid).astype(np.int32))


def _to_u8(values: np.ndarray) -> np.ndarray:
    """0..255 floats to uint8, truncating like the kernel's per-pixel writes."""
    return np.ascontiguousarray(np.minimum(values, 255.0).astype(np.uint8))


def _is_int(v) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)


def check_camera(width, height, hfov_deg, camera_height) -> None:
    """IgnavError naming the first camera setting a Renderer cannot use (sizes in pixels, fov in deg)."""

    if not (_is_int(width) and _is_int(height) and width >= 1 and height >= 1):
        raise IgnavError(
            f"image size must be positive integers (pixels), got width={width!r} height={height!r}"
        )
    if not (_is_number(hfov_deg) and 1.0 <= hfov_deg <= 170.0):
        raise IgnavError(f"hfov_deg must be a number in [1, 170] (degrees), got {hfov_deg!r}")
    if not (_is_number(camera_height) and 0.0 < camera_height < WALL_HEIGHT):
        raise IgnavError(
            f"camera_height must be a number in (0, {WALL_HEIGHT}) m, got {camera_height!r}"
        )


class Renderer:
    """Renders RGB (uint8 [H,W,3]) and depth (float32 [H,W], metres) views of one scene."""

    def __init__(
        self,
        scene: Scene,
        width: int = 128,
        height: int = 128,
        hfov_deg: float = 90.0,
        camera_height: float = 1.25,
    ) -> None:
        check_camera(width, height, hfov_deg, camera_height)
        self.scene = scene
        self.width, self.height = int(width), int(height)
        self.hfov_deg = float(hfov_deg)
        self.camera_height = float(camera_height)
        self._tan_half = math.tan(math.radians(self.hfov_deg) / 2.0)
        s = scene
        # Per-row tables: on a flat floor/ceiling the distance of a pixel depends only on its row,
        # so their shaded colours can be looked up per (room, row).
        f = 0.5 * self.width / self._tan_half
        rows = np.arange(self.height) + 0.5 - 0.5 * self.height
        row_inv = np.divide(1.0, rows, out=np.zeros_like(rows), where=rows != 0)
        floor_t = np.where(rows > 0, self.camera_height * f * row_inv, np.inf)
        ceil_t = np.where(rows < 0, -(WALL_HEIGHT - self.camera_height) * f * row_inv, np.inf)
        floor_s = np.where(rows > 0, 1.0 / (1.0 + FOG * floor_t), 0.0)
        ceil_s = np.where(rows < 0, CEILING_SHADE / (1.0 + FOG * ceil_t), 0.0)
        floor_lut = _to_u8(s.floor_col[:, :, None, :] * 255.0 * floor_s[None, None, :, None])
        ceil_lut = _to_u8(s.ceil_col[:, None, :] * 255.0 * ceil_s[None, :, None])
        # Colours pre-scaled to 0..255 so the kernel does one multiply per channel.
        self._tables = (
            s.kind, surface_ids(s), s.height, s.room, s.furniture, s.picture,
            s.wall_tex, s.wall_col * 255.0, s.floor_tex, floor_lut, ceil_lut,
            s.furn_col * 255.0, s.pic_u0, s.pic_len, s.pic_z0, s.pic_z1, s.pic_pattern,
            s.pic_col * 255.0, float(s.cell), row_inv, floor_t, ceil_t,
        )  # fmt: skip
        self._no_rgb = np.zeros((1, 1, 3), np.uint8)
        self._no_depth = np.zeros((1, 1), np.float32)

    def _run(self, x, y, heading_rad, rgb, depth, want_rgb, want_depth) -> None:
        render_kernel(
            *self._tables, float(x), float(y), float(heading_rad), self._tan_half, self.camera_height,
            rgb, depth, want_rgb, want_depth,
        )  # fmt: skip

    def render(self, x: float, y: float, heading_rad: float) -> np.ndarray:
        """RGB view uint8 [H,W,3] from (x, y) looking along `heading_rad`."""
        rgb = np.empty((self.height, self.width, 3), np.uint8)
        self._run(x, y, heading_rad, rgb, self._no_depth, True, False)
        return rgb

    def render_depth(self, x: float, y: float, heading_rad: float) -> np.ndarray:
        """Perpendicular depth in metres, float32 [H,W]."""
        depth = np.empty((self.height, self.width), np.float32)
        self._run(x, y, heading_rad, self._no_rgb, depth, False, True)
        return depth

    def render_rgbd(self, x: float, y: float, heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Both views from one pass."""
        rgb = np.empty((self.height, self.width, 3), np.uint8)
        depth = np.empty((self.height, self.width), np.float32)
        self._run(x, y, heading_rad, rgb, depth, True, True)
        return rgb, depth
