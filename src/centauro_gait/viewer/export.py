"""A self-contained HTML file of a walk: MeshCat's viewer, the meshes and the animation inline.

The file needs no server and no network: MeshCat's JavaScript (``main.min.js``, ~0.85 MB)
and every drawing command are embedded. What keeps it small and makes it testable:

- **each mesh once, indexed**: the robot's 45 visual geometries use 19 distinct STL files
  (the four legs share theirs); each is stored once, as an indexed triangle list (shared
  vertices merged, float32 positions, uint16/uint32 indices, ~4x smaller than the STL), and
  the commands refer to it by index, rebuilt in the browser before MeshCat reads the command
  (flat-shaded, like the STL's per-face normals);
- **single-precision numbers, animation as arrays**: every float is stored as float32 (0.1 µm
  at 1 m); each animation track is two float32 arrays (times, values; the frame times,
  common to every track, once), expanded into MeshCat's keys in the browser;
- **a time in the address**: ``walk.html#t=1.5`` opens paused at 1.5 s of the animation
  (the run's time minus that of the first frame), ``#t=1.5&robot=0`` hides the robot (the
  markers stay); without a fragment the animation plays once from the start. The page's
  ``centauroShow(t, robot)`` does the same from a script (it returns a Promise resolved once
  the frame is drawn) and ``window.centauroReady`` is true once the scene is loaded.
"""

from __future__ import annotations

import base64
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runs.storage import write_text
from .animation import DEFAULT_FPS, Source, load_view
from .scene import ROBOT_NODE, RecordingWindow, draw_walk, import_meshcat

#: Prefix of a mesh reference in a command (followed by the mesh's index).
MESH_REF = "@mesh:"

_HOOK = """
function bytes(b64) {
  var s = atob(b64), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  return a;
}
var MESHES = MESH_DATA.map(function (m) {
  var index = m[2] === "Uint16Array" ? new Uint16Array(bytes(m[1]).buffer)
                                     : new Uint32Array(bytes(m[1]).buffer);
  return {position: new Float32Array(bytes(m[0]).buffer), index: index, type: m[2]};
});
var ARRAYS = ARRAY_DATA.map(function (b) { return new Float32Array(bytes(b).buffer); });
var _handle = viewer.handle_command.bind(viewer);
viewer.handle_command = function (cmd) {
  if (cmd.type === "set_object" && cmd.object && cmd.object.geometries) {
    cmd.object.geometries.forEach(function (g) {
      if (typeof g.data !== "string" || g.data.indexOf("MESH_REF") !== 0) return;
      var m = MESHES[parseInt(g.data.slice(MESH_REF_LEN), 10)];
      g.type = "BufferGeometry";
      delete g.format;
      g.data = {
        attributes: {position: {itemSize: 3, type: "Float32Array", array: m.position,
                                normalized: false}},
        index: {itemSize: 1, type: m.type, array: m.index, normalized: false}
      };
    });
  }
  if (cmd.type === "set_animation") cmd.animations.forEach(function (an) {
    an.clip.tracks.forEach(function (tr) {
      if (tr.times === undefined) return;
      var times = ARRAYS[tr.times], vals = ARRAYS[tr.values], n = tr.size, keys = [];
      for (var i = 0; i < times.length; i++)
        keys.push({time: times[i], value: Array.from(vals.subarray(i * n, (i + 1) * n))});
      tr.keys = keys;
      delete tr.times; delete tr.values; delete tr.size;  // three.js reads them if present
    });
  });
  _handle(cmd);
};
function run(b64) { viewer.handle_command_bytearray(bytes(b64)); }
"""

_TIME = """
window.centauroShow = function (t, robot) {
  viewer.set_property(["meshcat", "ROBOT_NODE"], "visible", robot !== false);
  var a = viewer.animator;
  if (t !== null && t !== undefined) {
    a.pause();
    a.seek(t);
    a.display_progress(t);
  }
  viewer.set_dirty();
  return new Promise(function (done) {
    requestAnimationFrame(function () { requestAnimationFrame(function () { done(a.time); }); });
  });
};
(function () {
  var p = new URLSearchParams(location.hash.slice(1) || location.search.slice(1));
  if (p.has("t") || p.get("robot") === "0")
    centauroShow(p.has("t") ? parseFloat(p.get("t")) : null, p.get("robot") !== "0");
  window.centauroReady = true;
})();
"""

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{mainjs}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var MESH_DATA = {meshes};
var ARRAY_DATA = {arrays};
{hook}
{commands}
{time}
</script>
</body>
</html>
"""


@dataclass(frozen=True)
class HtmlStats:
    """What :func:`write_html` wrote.

    Attributes:
        path: The HTML file.
        size: Its size (bytes).
        n_frames: Frames of the animation. fps: Their rate (frames/s).
        n_meshes: Distinct mesh files embedded. seconds: Wall time to build and write it (s).
    """

    path: Path
    size: int
    n_frames: int
    fps: float
    n_meshes: int
    seconds: float


def indexed_stl(raw: bytes) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices (V, 3) float32, triangle indices (T, 3) uint16/uint32) of a binary STL with
    shared vertices merged; None if ``raw`` is not a binary STL (then sent as it is)."""
    if len(raw) < 84:
        return None
    n = int(np.frombuffer(raw, np.uint32, 1, 80)[0])
    if len(raw) != 84 + 50 * n or n == 0:
        return None
    tri = np.frombuffer(raw, _STL_TRIANGLE, n, 84)
    verts, inv = np.unique(tri["v"].reshape(-1, 3), axis=0, return_inverse=True)
    dtype = np.uint16 if len(verts) < 2**16 else np.uint32
    return verts.astype(np.float32), inv.reshape(-1, 3).astype(dtype)


_STL_TRIANGLE = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def _b64(arr: np.ndarray) -> str:
    """Base64 of the array's bytes, little-endian (JavaScript's typed arrays on every
    platform that runs a browser)."""
    return base64.b64encode(arr.astype(arr.dtype.newbyteorder("<")).tobytes()).decode("ascii")


def _dedupe_meshes(cmd: dict, index: dict[bytes, int], meshes: list) -> dict:
    """``cmd`` with each STL geometry replaced by a reference into ``meshes`` (``index``:
    sha256 of a file's bytes → its position there) and its materials flat-shaded, like the
    STL's per-face normals; ``cmd`` itself is left as it is."""
    obj = cmd.get("object") if cmd.get("type") == "set_object" else None
    if not obj or not any(_is_stl(g) for g in obj.get("geometries", ())):
        return cmd
    geoms = []
    for geom in obj["geometries"]:
        if _is_stl(geom):
            raw = bytes(getattr(geom.get("data"), "data", b""))  # umsgpack.Ext of the file
            key = hashlib.sha256(raw).digest()
            if key not in index:
                mesh = indexed_stl(raw)
                if mesh is None:  # not a binary STL: as it is
                    geoms.append(geom)
                    continue
                verts, faces = mesh
                index[key] = len(meshes)
                meshes.append([_b64(verts), _b64(faces), _TYPED[faces.dtype.type]])
            geom = {**geom, "data": f"{MESH_REF}{index[key]}"}
        geoms.append(geom)
    mats = [{**m, "flatShading": True} for m in obj.get("materials", ())]
    return {**cmd, "object": {**obj, "geometries": geoms, "materials": mats}}


def _is_stl(geom: dict) -> bool:
    return geom.get("type") in ("_meshfile", "_meshfile_geometry") and geom.get("format") == "stl"


_TYPED = {np.uint16: "Uint16Array", np.uint32: "Uint32Array"}


def _compact_animation(cmd: dict, arrays: list[str], index: dict[str, int]) -> dict:
    """``cmd`` (a ``set_animation``) with each numeric track's keys replaced by two float32
    arrays in ``arrays`` (times, values; a repeated array stored once, ``index``: its base64 →
    position), expanded back into keys in the browser; ``cmd`` itself is left as it is."""
    if cmd.get("type") != "set_animation":
        return cmd

    def ref(values) -> int:
        b64 = _b64(np.asarray(values, dtype=np.float32).ravel())
        if b64 not in index:
            index[b64] = len(arrays)
            arrays.append(b64)
        return index[b64]

    anims = []
    for an in cmd["animations"]:
        tracks = []
        for tr in an["clip"]["tracks"]:
            vals = [k["value"] for k in tr["keys"]]
            if not vals or not all(isinstance(v, list) and len(v) == len(vals[0]) for v in vals):
                tracks.append(tr)  # booleans (visibility) stay as keys
                continue
            times = [k["time"] for k in tr["keys"]]
            tracks.append({"name": tr["name"], "type": tr["type"], "times": ref(times),
                           "values": ref(vals), "size": len(vals[0])})  # fmt: skip
        anims.append({**an, "clip": {**an["clip"], "tracks": tracks}})
    return {**cmd, "animations": anims}


def html_of_commands(commands: list[dict], title: str = "centauro_gait") -> tuple[str, int]:
    """The HTML page replaying ``commands`` (lowered MeshCat commands, in order); and the
    number of distinct meshes embedded."""
    import umsgpack  # a dependency of meshcat

    meshcat, _, _ = import_meshcat()
    index: dict[bytes, int] = {}
    meshes: list = []
    arrays: list[str] = []
    array_index: dict[str, int] = {}
    lines = []
    for cmd in commands:
        cmd = _compact_animation(_dedupe_meshes(cmd, index, meshes), arrays, array_index)
        packed = umsgpack.packb(cmd, force_float_precision="single")
        b64 = base64.b64encode(packed).decode("ascii")
        lines.append(f'run("{b64}");')
    mainjs = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
    hook = _HOOK.replace("MESH_REF_LEN", str(len(MESH_REF))).replace("MESH_REF", MESH_REF)
    page = _PAGE.format(
        title=title,
        mainjs=mainjs.replace("</script>", "<\\/script>"),
        meshes=json.dumps(meshes),
        arrays=json.dumps(arrays),
        hook=hook,
        commands="\n".join(lines),
        time=_TIME.replace("ROBOT_NODE", ROBOT_NODE),
    )
    return page, len(meshes)


def record_walk(run_dir: Path | str, source: Source = "joints", fps: float = DEFAULT_FPS):
    """(commands, view data) of the walk in ``run_dir`` drawn without a MeshCat server."""
    meshcat, _, _ = import_meshcat()
    data = load_view(run_dir, source, fps)
    window = RecordingWindow()
    draw_walk(meshcat.Visualizer(window=window), data)
    return window.commands, data


def write_html(
    run_dir: Path | str, out: Path | str, source: Source = "joints", fps: float = DEFAULT_FPS
) -> HtmlStats:
    """Write the self-contained HTML of the walk in ``run_dir`` to ``out`` (atomically:
    a temporary file renamed); return what was written.

    Raises:
        RunFileError: a run file missing, corrupt or of another run.
        ParameterError: ``fps``/``source`` out of range.
    """
    t0 = time.perf_counter()
    commands, data = record_walk(run_dir, source, fps)
    title = f"centauro_gait: {Path(run_dir).resolve().name} ({data.source})"
    page, n_meshes = html_of_commands(commands, title)
    out = Path(out)
    write_text(out, page)
    return HtmlStats(
        path=out,
        size=out.stat().st_size,
        n_frames=data.n_frames,
        fps=data.fps,
        n_meshes=n_meshes,
        seconds=time.perf_counter() - t0,
    )
