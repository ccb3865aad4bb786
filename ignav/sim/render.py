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

from ignav.sim.scenes import FURNITURE, WALL, WALL_HEIGHT, Scene

_FOG = 0.09  # brightness = 1 / (1 + _FOG * distance)


@numba.njit(cache=True, fastmath=True)
def _frac(v):
    return v - math.floor(v)


@numba.njit(cache=True, fastmath=True)
def _wall_pattern(tex, u, z):
    """Blend factor (0 base colour, 1 pattern colour) of wall texture `tex` at (along, height)."""
    if tex == 1:  # vertical stripes
        return 1.0 if _frac(u / 0.3) < 0.5 else 0.0
    if tex == 2:  # wainscot with a rail
        if z < 0.85:
            return 1.0
        return 0.6 if z < 0.92 else 0.0
    if tex == 3:  # bricks
        row = math.floor(z / 0.25)
        off = 0.25 if (int(row) & 1) == 1 else 0.0
        if _frac(z / 0.25) < 0.1 or _frac((u + off) / 0.5) < 0.05:
            return 1.0
        return 0.0
    if tex == 4:  # large checker
        return float((math.floor(u / 0.5) + math.floor(z / 0.5)) & 1)
    if tex == 5:  # horizontal bands
        return 1.0 if _frac(z / 0.2) < 0.5 else 0.0
    return 0.0


@numba.njit(cache=True, fastmath=True)
def _floor_pattern(tex, x, y):
    """Blend factor of floor texture `tex` at world (x, y)."""
    if tex == 0:  # checker tiles
        return float((math.floor(x / 0.5) + math.floor(y / 0.5)) & 1)
    if tex == 1:  # planks along x, staggered
        row = math.floor(y / 0.2)
        if _frac(y / 0.2) < 0.08 or _frac((x + 0.37 * row) / 1.2) < 0.02:
            return 1.0
        return 0.0
    if tex == 2:  # tiles with grout lines
        return 1.0 if (_frac(x / 0.6) < 0.06 or _frac(y / 0.6) < 0.06) else 0.0
    # diamond checker
    return float((math.floor((x + y) / 0.4) + math.floor((x - y) / 0.4)) & 1)


@numba.njit(cache=True, fastmath=True)
def _put(rgb, r, c, cr, cg, cb, shade):
    s = 255.0 * shade
    rgb[r, c, 0] = min(255, int(cr * s))
    rgb[r, c, 1] = min(255, int(cg * s))
    rgb[r, c, 2] = min(255, int(cb * s))


@numba.njit(cache=True, fastmath=True)
def render_kernel(
    kind, height, room, furn, pic,
    wall_tex, wall_col, floor_tex, floor_col, ceil_col, furn_col,
    pic_u0, pic_len, pic_z0, pic_z1, pic_pattern, pic_col,
    cell, px, py, heading, tan_half, cam_h, rgb, depth, want_rgb, want_depth,
):  # fmt: skip
    """Fill `rgb` [H,W,3] uint8 and/or `depth` [H,W] float32 for a camera at (px, py, heading)."""
    H, W = depth.shape[0], depth.shape[1]
    if want_rgb:
        H, W = rgb.shape[0], rgb.shape[1]
    ny, nx = kind.shape
    dirx, diry = math.cos(heading), math.sin(heading)
    rightx, righty = diry, -dirx
    f = 0.5 * W / tan_half
    hz = 0.5 * H
    top_k = (WALL_HEIGHT - cam_h) * f
    for c in range(W):
        s = (2.0 * (c + 0.5) / W - 1.0) * tan_half
        rdx = dirx + rightx * s
        rdy = diry + righty * s
        mx = int(px / cell)
        my = int(py / cell)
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
        t_in = 0.0
        cur_h = 0.0
        cur_room = max(room[my, mx], 0) if 0 <= my < ny and 0 <= mx < nx else 0
        cur_furn = -1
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
            # Horizontal surface of the cell we are leaving (floor or block top), t_in..t_out.
            if lo > 0 and t_out > 1e-9:
                k = (cam_h - cur_h) * f
                r_top = max(math.ceil(hz + k / t_out - 0.5), 0)
                r_bot = lo if t_in <= 0.0 else min(lo, math.ceil(hz + k / t_in - 0.5))
                for r in range(r_top, r_bot):
                    t = k / (r + 0.5 - hz)
                    if want_rgb:
                        wx = px + rdx * t
                        wy = py + rdy * t
                        shade = 1.0 / (1.0 + _FOG * t)
                        if cur_furn >= 0:
                            _put(
                                rgb,
                                r,
                                c,
                                furn_col[cur_furn, 0],
                                furn_col[cur_furn, 1],
                                furn_col[cur_furn, 2],
                                1.1 * shade,
                            )
                        else:
                            a = _floor_pattern(floor_tex[cur_room], wx, wy)
                            b = 1.0 - a
                            _put(
                                rgb, r, c,
                                b * floor_col[cur_room, 0, 0] + a * floor_col[cur_room, 1, 0],
                                b * floor_col[cur_room, 0, 1] + a * floor_col[cur_room, 1, 1],
                                b * floor_col[cur_room, 0, 2] + a * floor_col[cur_room, 1, 2],
                                shade,
                            )  # fmt: skip
                    if want_depth:
                        depth[r, c] = t
                if r_top < lo:
                    lo = r_top
            if mx < 0 or my < 0 or mx >= nx or my >= ny:
                break
            kd = kind[my, mx]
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
                wshade = side_shade / (1.0 + _FOG * t)
                tex = wall_tex[cur_room]
                for r in range(r_wt, r_wb):
                    if want_depth:
                        depth[r, c] = t
                    if not want_rgb:
                        continue
                    z = cam_h - (r + 0.5 - hz) * t / f
                    if p >= 0 and pic_z0[p] <= z <= pic_z1[p]:
                        uu = (u - pic_u0[p]) / pic_len[p]
                        vv = (z - pic_z0[p]) / (pic_z1[p] - pic_z0[p])
                        q = _picture_colour(pic_pattern[p], uu, vv)
                        _put(
                            rgb, r, c, pic_col[p, q, 0], pic_col[p, q, 1], pic_col[p, q, 2], wshade
                        )
                    else:
                        a = _wall_pattern(tex, u, z)
                        b = 1.0 - a
                        _put(
                            rgb, r, c,
                            b * wall_col[cur_room, 0, 0] + a * wall_col[cur_room, 1, 0],
                            b * wall_col[cur_room, 0, 1] + a * wall_col[cur_room, 1, 1],
                            b * wall_col[cur_room, 0, 2] + a * wall_col[cur_room, 1, 2],
                            wshade,
                        )  # fmt: skip
                # Ceiling above the wall top: look up the room under each ceiling point.
                for r in range(0, r_wt):
                    t = top_k / (hz - (r + 0.5))
                    if want_depth:
                        depth[r, c] = t
                    if want_rgb:
                        wx = px + rdx * t
                        wy = py + rdy * t
                        ci = min(max(int(wy / cell), 0), ny - 1)
                        cj = min(max(int(wx / cell), 0), nx - 1)
                        rr = room[ci, cj]
                        if rr < 0:
                            rr = cur_room
                        line = 0.7 if (_frac(wx) < 0.02 or _frac(wy) < 0.02) else 1.0
                        _put(
                            rgb,
                            r,
                            c,
                            ceil_col[rr, 0],
                            ceil_col[rr, 1],
                            ceil_col[rr, 2],
                            line * 0.95 / (1.0 + _FOG * t),
                        )
                lo = 0
                break
            h2 = height[my, mx]
            if h2 > cur_h and lo > 0 and t_out > 1e-9:
                # Vertical side of a block (or a step up onto a taller one) at t_out.
                r_a = max(math.ceil(hz + (cam_h - h2) * f / t_out - 0.5), 0)
                r_b = min(lo, math.ceil(hz + (cam_h - cur_h) * f / t_out - 0.5))
                fi = furn[my, mx]
                sh = (0.85 if side == 0 else 0.7) / (1.0 + _FOG * t_out)
                for r in range(r_a, r_b):
                    if want_rgb:
                        z = cam_h - (r + 0.5 - hz) * t_out / f
                        edge = (
                            0.75 if h2 - z < 0.04 else 1.0
                        )  # dark lip so block tops read as edges
                        _put(
                            rgb, r, c, furn_col[fi, 0], furn_col[fi, 1], furn_col[fi, 2], sh * edge
                        )
                    if want_depth:
                        depth[r, c] = t_out
                if r_a < lo:
                    lo = r_a
            cur_h = h2
            cur_furn = furn[my, mx] if kd == FURNITURE else -1
            rr = room[my, mx]
            if rr >= 0:
                cur_room = rr
            t_in = t_out
        # Safety: a ray that left the grid without a wall paints the rest black (never happens in
        # generated scenes, whose border is walled).
        for r in range(0, lo):
            if want_rgb:
                rgb[r, c, 0] = 0
                rgb[r, c, 1] = 0
                rgb[r, c, 2] = 0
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
        from ignav.errors import IgnavError

        if (
            not (isinstance(width, int | np.integer) and isinstance(height, int | np.integer))
            or width < 1
            or height < 1
        ):
            raise IgnavError(f"image size must be positive integers, got {width}x{height}")
        if not 1.0 <= hfov_deg <= 170.0:
            raise IgnavError(f"hfov_deg must lie in [1, 170], got {hfov_deg}")
        if not 0.0 < camera_height < WALL_HEIGHT:
            raise IgnavError(f"camera_height must lie in (0, {WALL_HEIGHT}) m, got {camera_height}")
        self.scene = scene
        self.width, self.height = int(width), int(height)
        self.hfov_deg = float(hfov_deg)
        self.camera_height = float(camera_height)
        self._tan_half = math.tan(math.radians(self.hfov_deg) / 2.0)
        s = scene
        self._tables = (
            s.kind, s.height, s.room, s.furniture, s.picture,
            s.wall_tex, s.wall_col, s.floor_tex, s.floor_col, s.ceil_col, s.furn_col,
            s.pic_u0, s.pic_len, s.pic_z0, s.pic_z1, s.pic_pattern, s.pic_col, float(s.cell),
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
