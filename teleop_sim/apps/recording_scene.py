"""The 3D scene of a recording: both sites' MuJoCo geoms, tip traces, force arrows, tendons.

Everything here is logged from :attr:`Result.geometry` — body poses at the reduced geometry rate
(``[output] rerun_geometry_rate``, default 60 Hz) — and from the compiled ``MjModel`` of the run's
world, in the world frame (m). Entity layout under ``/world``:

=====================================  ======================================================
entity                                 content
=====================================  ======================================================
``world/bodies/<body>``                ``Transform3D`` of the body (static if it never moves)
``world/bodies/<body>/<geom>``         the geom's shape, static, in the body frame
``world/bodies/master.hand/marker``    a sphere standing for the operator's hand (no geom)
``world/tendons/<tendon>``             ``LineStrips3D`` through the tendon's sites (cords)
``world/tips/{master,slave}``          ``Points3D``, tip site position per geometry frame
``world/traces/{master,slave}``        ``LineStrips3D``, static: the whole tip path
``world/forces/operator``              ``Arrows3D`` of ``master.f`` at the master tip
``world/forces/environment``           ``Arrows3D`` of ``slave.f`` at the slave tip
=====================================  ======================================================

Body names ``master/link1`` become ``master.link1`` so that no body is nested under another
body's entity (Rerun composes the transforms of nested entities).

Contact points: the Result holds no per-contact data, so the environment arrow is the slave's
total tip interaction force ``slave.f`` drawn at the tool (see :func:`log_forces`).
"""

from __future__ import annotations

import math
import re
from typing import Any

import mujoco
import numpy as np
import rerun as rr

WORLD = "world"
TIMELINE = "sim_time"  # the one timeline of every recording (duration, ns)
HAND_MARKER_RADIUS = 0.015  # m, chosen: a fingertip-sized sphere; the hand body has no geom
TIP_POINT_RADIUS = 0.006  # m
TRACE_RADIUS = 0.002  # m
ARROW_TARGET_LENGTH = 0.15  # m, the largest force arrow of a run is drawn at most this long
PLANE_HALF_SIZE = 1.0  # m, drawn extent of an infinite MuJoCo plane (size 0)
_VISIBLE_GROUPS = 2  # MuJoCo shows geom groups 0-2 by default; 3+ are collision duplicates
_SIDE_COLORS = {"master": (40, 110, 220, 255), "slave": (230, 120, 30, 255)}
_HAND_COLOR = (230, 180, 150, 255)
_FORCE_COLORS = {"operator": (40, 170, 80, 255), "environment": (210, 40, 40, 255)}
_SAFE = re.compile(r"[^A-Za-z0-9_.\-]")


def safe_part(name: str) -> str:
    """An entity-path part for a MuJoCo name: ``/`` becomes ``.``, other odd characters ``_``."""
    return _SAFE.sub("_", name.replace("/", "."))


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions (…, 4) w x y z → Rerun's x y z w."""
    return np.ascontiguousarray(q[..., [1, 2, 3, 0]])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (…, 3) by unit quaternions q (…, 4) in wxyz order.

    v' = v + 2w (u × v) + 2 u × (u × v), u = (x, y, z): the expanded form of q v q*.
    """
    w = q[..., :1]
    u = q[..., 1:]
    uv = np.cross(u, v)
    return v + 2.0 * w * uv + 2.0 * np.cross(u, uv)


def site_world_positions(model: mujoco.MjModel, geometry: dict[str, np.ndarray],
                         site: int) -> np.ndarray:
    """World position (G, 3), m, of ``site`` at each geometry frame, from its body's pose."""
    body = int(model.site_bodyid[site])
    xpos = geometry["xpos"][:, body]
    xquat = geometry["xquat"][:, body]
    local = np.broadcast_to(model.site_pos[site], xpos.shape)
    return xpos + rotate(xquat, local)


def _body_name(model: mujoco.MjModel, b: int) -> str:
    name = model.body(b).name
    return safe_part(name) if name else f"body_{b}"


def _geom_name(model: mujoco.MjModel, g: int) -> str:
    name = model.geom(g).name
    return safe_part(name) if name else f"geom_{g}"


def _rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    rgba = model.mat_rgba[model.geom_matid[g]] if model.geom_matid[g] >= 0 else model.geom_rgba[g]
    return np.clip(np.round(np.asarray(rgba) * 255.0), 0, 255).astype(np.uint8)


def shown_geoms(model: mujoco.MjModel) -> list[int]:
    """Geoms to draw: visual groups 0-2, plus every geom of a body that has none of those.

    The arms and environments carry a visual and a collision duplicate of each shape; the
    collision-only bodies (the slave's tool sphere) would otherwise vanish.
    """
    groups = np.asarray(model.geom_group)
    bodies = np.asarray(model.geom_bodyid)
    has_visual = {int(b) for b, grp in zip(bodies, groups, strict=True) if grp <= _VISIBLE_GROUPS}
    out = []
    for g in range(model.ngeom):
        if model.geom_rgba[g][3] <= 0.0 and model.geom_matid[g] < 0:
            continue
        if groups[g] <= _VISIBLE_GROUPS or int(bodies[g]) not in has_visual:
            out.append(g)
    return out


def geom_archetype(model: mujoco.MjModel, g: int) -> Any | None:
    """The Rerun archetype of geom ``g`` in its own frame (None for hfield/SDF geoms)."""
    typ = int(model.geom_type[g])
    size = np.asarray(model.geom_size[g], dtype=float)
    color = _rgba(model, g)
    G = mujoco.mjtGeom
    if typ == G.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if typ == G.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if typ == G.mjGEOM_CAPSULE:
        # MuJoCo: centred, half-length size[1] along z; Rerun: from the origin along +z.
        return rr.Capsules3D(lengths=[2.0 * size[1]], radii=[size[0]],
                             translations=[[0.0, 0.0, -size[1]]], colors=[color])
    if typ == G.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2.0 * size[1]], radii=[size[0]], colors=[color],
                              fill_mode="solid")
    if typ == G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if typ == G.mjGEOM_PLANE:
        hx = size[0] if size[0] > 0 else PLANE_HALF_SIZE
        hy = size[1] if size[1] > 0 else PLANE_HALF_SIZE
        return rr.Boxes3D(half_sizes=[[hx, hy, 1e-4]], colors=[color], fill_mode="solid")
    if typ == G.mjGEOM_MESH:
        mid = int(model.geom_dataid[g])
        va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
        return rr.Mesh3D(vertex_positions=np.asarray(model.mesh_vert[va:va + vn], np.float32),
                         triangle_indices=np.asarray(model.mesh_face[fa:fa + fn], np.uint32),
                         albedo_factor=color)
    return None


def time_column(t: np.ndarray, timeline: str = TIMELINE) -> rr.TimeColumn:
    """A duration time column from seconds, as integer ns ``round(t·1e9)``.

    Rerun's own float conversion truncates (3·0.001 s·1e9 → 2 999 999 ns); rounding keeps
    the full-rate and geometry-rate rows of one tick on the same instant.
    """
    ns = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(timeline, duration=ns.astype("timedelta64[ns]"))


def _times(geometry: dict[str, np.ndarray]) -> rr.TimeColumn:
    return time_column(geometry["t"], TIMELINE)


def log_bodies(rec: rr.RecordingStream, model: mujoco.MjModel,
               geometry: dict[str, np.ndarray], extra_bodies: list[int]) -> list[str]:
    """Log every body owning a shown geom (and ``extra_bodies``) with its geoms; entity paths."""
    geoms = shown_geoms(model)
    bodies = sorted({int(model.geom_bodyid[g]) for g in geoms} | set(extra_bodies))
    idx = _times(geometry)
    paths = []
    for b in bodies:
        path = f"{WORLD}/bodies/{_body_name(model, b)}"
        paths.append(path)
        if b == 0:
            continue  # the world body: identity
        xpos = geometry["xpos"][:, b]
        xquat = geometry["xquat"][:, b]
        if len(xpos) and np.ptp(xpos, axis=0).max() == 0.0 and np.ptp(xquat, axis=0).max() == 0.0:
            rec.log(path, rr.Transform3D(translation=xpos[0],
                                         quaternion=quat_wxyz_to_xyzw(xquat[0])), static=True)
        elif len(xpos):
            rec.send_columns(path, indexes=[idx], columns=rr.Transform3D.columns(
                translation=xpos, quaternion=quat_wxyz_to_xyzw(xquat)), strict=True)
    for g in geoms:
        arch = geom_archetype(model, g)
        if arch is None:
            continue
        b = int(model.geom_bodyid[g])
        path = f"{WORLD}/bodies/{_body_name(model, b)}/{_geom_name(model, g)}"
        rec.log(path, rr.Transform3D(translation=model.geom_pos[g],
                                     quaternion=quat_wxyz_to_xyzw(model.geom_quat[g])),
                static=True)
        rec.log(path, arch, static=True)
    return paths


def log_hand(rec: rr.RecordingStream, model: mujoco.MjModel, hand_body: int) -> str:
    """A sphere at the operator's hand body (it carries a site only)."""
    path = f"{WORLD}/bodies/{_body_name(model, hand_body)}/marker"
    rec.log(path, rr.Ellipsoids3D(half_sizes=[[HAND_MARKER_RADIUS] * 3], colors=[_HAND_COLOR],
                                  fill_mode="solid"), static=True)
    return path


def log_tendons(rec: rr.RecordingStream, model: mujoco.MjModel,
                geometry: dict[str, np.ndarray]) -> list[str]:
    """Spatial tendons (the elastic cord) as a polyline through their site wraps, per frame."""
    paths = []
    site_wrap = int(mujoco.mjtWrap.mjWRAP_SITE)
    for ten in range(model.ntendon):
        adr, num = int(model.tendon_adr[ten]), int(model.tendon_num[ten])
        sites = [int(model.wrap_objid[adr + i]) for i in range(num)
                 if int(model.wrap_type[adr + i]) == site_wrap]
        if len(sites) < 2 or len(geometry["t"]) == 0:
            continue
        pts = np.stack([site_world_positions(model, geometry, s) for s in sites], axis=1)
        name = model.tendon(ten).name or f"tendon_{ten}"
        path = f"{WORLD}/tendons/{safe_part(name)}"
        color = np.clip(np.round(model.tendon_rgba[ten] * 255.0), 0, 255).astype(np.uint8)
        rec.log(path, rr.LineStrips3D.from_fields(colors=[color],
                                                  radii=[max(model.tendon_width[ten], 1e-3)]),
                static=True)
        rec.send_columns(path, indexes=[_times(geometry)],
                         columns=rr.LineStrips3D.columns(strips=list(pts)), strict=True)
        paths.append(path)
    return paths


def log_tips(rec: rr.RecordingStream, model: mujoco.MjModel, geometry: dict[str, np.ndarray],
             tip_sites: dict[str, int]) -> dict[str, np.ndarray]:
    """Tip point per frame and the static whole-run trace of each side; returns the positions."""
    out = {}
    for side, site in tip_sites.items():
        pts = site_world_positions(model, geometry, site)
        out[side] = pts
        if len(pts) == 0:
            continue
        color = _SIDE_COLORS[side]
        rec.log(f"{WORLD}/tips/{side}", rr.Points3D.from_fields(colors=[color],
                                                                radii=[TIP_POINT_RADIUS]),
                static=True)
        rec.send_columns(f"{WORLD}/tips/{side}", indexes=[_times(geometry)],
                         columns=rr.Points3D.columns(positions=pts), strict=True)
        trace_color = (*color[:3], 160)
        rec.log(f"{WORLD}/traces/{side}", rr.LineStrips3D([pts], colors=[trace_color],
                                                          radii=[TRACE_RADIUS]), static=True)
    return out


def force_scale(*forces: np.ndarray) -> float:
    """Arrow length per newton (m/N): a 1-2-5 value so the largest force is ≤ 0.15 m long."""
    peak = max((float(np.nanmax(np.linalg.norm(f, axis=1))) for f in forces if len(f)),
               default=0.0)
    if not math.isfinite(peak) or peak <= 0.0:
        return 0.01
    raw = ARROW_TARGET_LENGTH / peak
    decade = 10.0 ** math.floor(math.log10(raw))
    for step in (5.0, 2.0, 1.0):
        if step * decade <= raw:
            return step * decade
    return decade  # pragma: no cover - raw >= decade always


def log_forces(rec: rr.RecordingStream, geometry: dict[str, np.ndarray], every: int,
               tips: dict[str, np.ndarray], forces: dict[str, np.ndarray]) -> float:
    """Arrows of the operator force (``master.f``) and environment force (``slave.f``).

    ``forces`` maps "operator"/"environment" to the full-rate (N, 2) world-xy force, N; it is
    sampled at the geometry ticks k = j·``every``. Returns the scale (m/N) used.
    """
    scale = force_scale(*forces.values())
    g = len(geometry["t"])
    for kind, side in (("operator", "master"), ("environment", "slave")):
        f = forces.get(kind)
        if f is None or g == 0 or side not in tips:
            continue
        sampled = np.zeros((g, 3))
        sub = f[::every][:g]
        sampled[:len(sub), :sub.shape[1]] = sub[:, :3]
        sampled = np.nan_to_num(sampled)
        path = f"{WORLD}/forces/{kind}"
        rec.log(path, rr.Arrows3D.from_fields(colors=[_FORCE_COLORS[kind]], radii=[0.003]),
                static=True)
        rec.send_columns(path, indexes=[_times(geometry)], columns=rr.Arrows3D.columns(
            origins=tips[side], vectors=sampled * scale), strict=True)
    return scale


def log_scene(rec: rr.RecordingStream, result: Any) -> dict[str, Any]:
    """Log the whole 3D scene of ``result``; returns {"force_scale": m/N, "paths": [...]}.

    Needs ``result.world`` (the run's World) and ``result.geometry``; does nothing without them.
    """
    world = getattr(result, "world", None)
    geometry = getattr(result, "geometry", None) or {}
    if world is None or "xpos" not in geometry:
        return {"force_scale": None, "paths": []}
    model = world.model
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    hand = _view_attr(world, "master", "body", model, mujoco.mjtObj.mjOBJ_BODY, "master/hand")
    tool = _view_attr(world, "slave", "body", model, mujoco.mjtObj.mjOBJ_BODY, "slave/tool")
    extra = [b for b in (hand, tool) if b >= 0]
    paths = log_bodies(rec, model, geometry, extra)
    if hand >= 0:
        paths.append(log_hand(rec, model, hand))
    paths += log_tendons(rec, model, geometry)
    tip_sites = {}
    for side in ("master", "slave"):
        s = _view_attr(world, side, "tip_site", model, mujoco.mjtObj.mjOBJ_SITE, f"{side}/tip")
        if s >= 0:
            tip_sites[side] = s
    tips = log_tips(rec, model, geometry, tip_sites)
    paths += [f"{WORLD}/tips/{s}" for s in tips] + [f"{WORLD}/traces/{s}" for s in tips]
    t = geometry["t"]
    every = _geometry_every(result, t)
    forces = {kind: np.asarray(result.arrays[name], dtype=float)
              for kind, name in (("operator", "master.f"), ("environment", "slave.f"))
              if name in result.arrays}
    scale = None
    if set(forces) == {"operator", "environment"}:
        scale = log_forces(rec, geometry, every, tips, forces)
        paths += [f"{WORLD}/forces/operator", f"{WORLD}/forces/environment"]
    return {"force_scale": scale, "paths": paths}


def _geometry_every(result: Any, t_geom: np.ndarray) -> int:
    """Ticks between geometry frames, from the two time bases (both are k·Δt)."""
    t = result.arrays["t"]
    if len(t_geom) < 2 or len(t) < 2:
        return 1
    return max(1, round((t_geom[1] - t_geom[0]) / (t[1] - t[0])))


def _view_attr(world: Any, side: str, attr: str, model: mujoco.MjModel, objtype: Any,
               name: str) -> int:
    view = getattr(world, side, None)
    value = getattr(view, attr, None)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return int(mujoco.mj_name2id(model, objtype, name))
