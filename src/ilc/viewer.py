"""Interactive views: a self-contained HTML page (WebGL) or a polyscope window.

:func:`write_html` writes ONE file that opens in any browser without network
access: the meshes are embedded as base64 of little-endian float32 / uint16
or uint32 / uint8 arrays inside a JSON block, and the renderer is a small
hand-written WebGL program inlined in the page (no third-party JavaScript).
One or two meshes are drawn side by side with per-vertex colours, smooth
(per-pixel Blinn-Phong) shading, landmark spheres and number labels. Drag
rotates both meshes together, the wheel zooms, right-drag (or shift-drag)
pans, double-click or ``r`` resets. A label is dimmed when its landmark is
hidden behind the surface (ray cast against the mesh).

The colours are those of :mod:`ilc.render` (same palette, same map
colouring, same checkerboard), so a page and a PNG of the same data agree.
"""

from __future__ import annotations

import base64
import html as _html
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from . import render
from .errors import IlcError, InvalidArgumentError, ShapeFileError

MAX_MESHES = 2


class NoDisplayError(IlcError):
    """No display to open a window on (DISPLAY / WAYLAND_DISPLAY unset), or the window failed."""


@dataclass
class ViewMesh:
    """One mesh of a page.

    Attributes
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    colors : (n, 3) float in [0, 1], optional
        Per-vertex colours; default: the neutral surface colour.
    points : list of dict
        Markers: ``{"position": (3,), "color": (3,), "label": str, "kind": "landmark" | "mean"}``.
    caption : str
    uv : (n, 2) float, optional
        Checkerboard coordinates (:func:`ilc.render.checker_uv`): dark cells
        are drawn per pixel where ``floor(u) + floor(v)`` is even.
    view : str or (look_dir, up_dir)
        Initial view (:func:`ilc.render.view_axes`).
    axes : (side, up, depth), optional
        Coordinate axes for ``view`` (default: :func:`ilc.render.shape_axes`).
    """

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray | None = None
    points: list = field(default_factory=list)
    caption: str = ""
    uv: np.ndarray | None = None
    view: object = "front"
    axes: tuple | None = None


def _b64(arr: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(arr, dtype=dtype).tobytes()).decode("ascii")


def _as_view_mesh(m) -> ViewMesh:
    if isinstance(m, ViewMesh):
        return m
    if isinstance(m, dict):
        return ViewMesh(**m)
    if hasattr(m, "vertices") and hasattr(m, "faces"):
        return ViewMesh(np.asarray(m.vertices), np.asarray(m.faces), caption=getattr(m, "name", "") or "")
    raise InvalidArgumentError(f"expected a ViewMesh, a dict or a Shape, got {type(m).__name__}")


def _encode_mesh(m: ViewMesh) -> dict:
    v = np.asarray(m.vertices, dtype=np.float64)
    f = np.asarray(m.faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise InvalidArgumentError(f"vertices must have shape (n, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InvalidArgumentError(f"faces must have shape (m, 3), got {f.shape}")
    if f.min() < 0 or f.max() >= len(v):
        raise InvalidArgumentError(f"face indices must lie in 0..{len(v) - 1}")
    look, up = render.view_axes(v, m.view, m.axes)
    right = np.cross(look, up)
    # rows: camera right, up, back (towards the viewer); OpenGL looks along -z
    basis = np.stack([right, up, -look])
    lo, hi = v.min(0), v.max(0)
    center = (lo + hi) / 2
    scale = 2.0 / max(float(np.linalg.norm(hi - lo)), 1e-12)
    vn = (v - center) * scale
    colors = np.broadcast_to(render.SURFACE_COLOR, v.shape) if m.colors is None else np.asarray(m.colors, dtype=np.float64)
    if colors.shape != v.shape:
        raise InvalidArgumentError(f"colors must have shape {v.shape}, got {colors.shape}")
    out = {
        "caption": str(m.caption or ""),
        "n": int(len(v)),
        "m": int(len(f)),
        "positions": _b64(vn, "<f4"),
        "index32": bool(len(v) > 65535),
        "faces": _b64(f, "<u4" if len(v) > 65535 else "<u2"),
        "colors": _b64(np.round(np.clip(colors, 0, 1) * 255), "u1"),
        "basis": np.round(basis, 6).tolist(),
        "radius": float(render.marker_radius(v) * scale),
        "points": [],
    }
    if m.uv is not None:
        uv = np.asarray(m.uv, dtype=np.float64)
        if uv.shape != (len(v), 2):
            raise InvalidArgumentError(f"uv must have shape ({len(v)}, 2), got {uv.shape}")
        out["uv"] = _b64(uv, "<f4")
    for p in m.points:
        pos = (np.asarray(p["position"], dtype=np.float64) - center) * scale
        col = np.clip(np.asarray(p.get("color", render.KARCHER_COLOR), dtype=np.float64), 0, 1)
        kind = p.get("kind", "landmark")
        out["points"].append({
            "p": np.round(pos, 6).tolist(),
            "c": "#%02x%02x%02x" % tuple(int(round(255 * c)) for c in col),
            "rgb": np.round(col, 4).tolist(),
            "label": str(p.get("label", "")),
            "kind": kind,
            "r": float(p.get("radius_scale", 1.0 if kind == "landmark" else 0.8)),
        })
    return out


def write_html(path, meshes, *, title: str | None = None, legend: Sequence | None = None,
               note: str | None = None) -> Path:
    """Write one self-contained interactive HTML page showing one or two meshes side by side.

    Parameters
    ----------
    path : path
        The ``.html`` file to write (atomically).
    meshes : ViewMesh, Shape or dict, or a list of one or two of them
    title : str, optional
    legend : list of (text, rgb) or (text, rgb, kind), optional
        Shown under the meshes.
    note : str, optional
        One line of explanation under the legend.

    Returns
    -------
    Path
    """
    from .io import write_text_atomic

    if path is None:
        raise InvalidArgumentError("path is required (where to write the HTML page)")
    path = Path(path)
    if path.exists() and path.is_dir():
        raise ShapeFileError(f"output is a directory: {path}")
    if not isinstance(meshes, (list, tuple)):
        meshes = [meshes]
    if not 1 <= len(meshes) <= MAX_MESHES:
        raise InvalidArgumentError(f"write_html shows one or two meshes, got {len(meshes)}")
    data = {
        "title": str(title or ""),
        "meshes": [_encode_mesh(_as_view_mesh(m)) for m in meshes],
        "legend": [
            {"text": str(item[0]),
             "c": "#%02x%02x%02x" % tuple(int(round(255 * float(c))) for c in np.clip(item[1], 0, 1)),
             "kind": item[2] if len(item) > 2 else "landmark"}
            for item in (legend or [])
        ],
        "note": str(note or ""),
        "dark": render.CHECKER_DARK,
    }
    blob = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    page = (_PAGE.replace("__TITLE__", _html.escape(title or "ilc viewer"))
            .replace("__CSS__", _CSS).replace("__JS__", _JS).replace("__DATA__", blob))
    write_text_atomic(path, page)
    return path


# ------------------------------------------------------------- wrappers
def _landmark_view_mesh(shape, landmarks, karcher_means, caption: str = "", colors=None, uv=None,
                        labels=None, scale: float = 1.0, axes=None) -> ViewMesh:
    idx, km = render.landmark_points(shape, landmarks, karcher_means)
    lc = render.landmark_colors(len(idx))
    labels = labels or [str(k + 1) for k in range(len(idx))]
    pts = [{"position": shape.vertices[v], "color": lc[k], "label": labels[k], "kind": "landmark", "radius_scale": scale}
           for k, v in enumerate(idx)]
    pts += [{"position": shape.vertices[v], "color": render.KARCHER_COLOR, "label": f"K{k + 1}", "kind": "mean"}
            for k, v in enumerate(km)]
    return ViewMesh(shape.vertices, shape.faces, colors, pts, caption, uv, axes=axes)


def html_landmarks(shape, landmarks, karcher_means=None, path=None, *, title: str | None = None,
                   axes=None) -> Path:
    """An interactive page of a shape with its landmarks (numbered 1, 2, ...) and Karcher means (K1, ...).

    Same arguments and colours as :func:`ilc.render.render_landmarks`.
    """
    idx, km = render.landmark_points(shape, landmarks, karcher_means)
    vm = _landmark_view_mesh(shape, idx, km, getattr(shape, "name", "") or "", axes=axes)
    lc = render.landmark_colors(len(idx))
    legend = [(f"{k + 1}: vertex {render._file_index(shape, v)}", lc[k]) for k, v in enumerate(idx)]
    if len(km):
        legend.append((f"K: Karcher mean{'s' if len(km) > 1 else ''} ({len(km)})", render.KARCHER_COLOR, "mean"))
    return write_html(path, [vm], title=title or f"{getattr(shape, 'name', 'shape')}: landmarks", legend=legend)


def html_match(source, target, point_map, landmark_pairs=None, path=None, *, mode: str = "xyz",
               transfer: str = "pull", title: str | None = None, axes=None) -> Path:
    """An interactive page of a map: source and target side by side, colours as in :func:`ilc.render.render_match`."""
    axes = render.shape_axes(source.vertices, axes)
    sc, tc, suv, tuv = render.map_fields(source, target, point_map, mode, transfer, axes)
    lp = render.check_pairs(landmark_pairs, source.n_vertices, target.n_vertices)
    if transfer == "pull":
        s_cap, t_cap = "source: target colours pulled back", "target: reference colours"
    else:
        s_cap, t_cap = "source: reference colours", "target: source colours pushed forward"
    sname, tname = getattr(source, "name", "") or "", getattr(target, "name", "") or ""
    s_vm = _landmark_view_mesh(source, lp[:, 0], [], f"{s_cap} \u2014 {sname}" if sname else s_cap, sc, suv,
                               scale=1.15, axes=axes)
    t_vm = _landmark_view_mesh(target, lp[:, 1], [], f"{t_cap} \u2014 {tname}" if tname else t_cap, tc, tuv,
                               scale=1.15, axes=axes)
    lc = render.landmark_colors(len(lp))
    legend = [(f"{k + 1}: {render._file_index(source, s)} \u2192 {render._file_index(target, t)}", lc[k])
              for k, (s, t) in enumerate(lp)]
    ref = "target" if transfer == "pull" else "source"
    note = f"colour: {ref} position (red: left/right side, green: height, blue: front/back)"
    if mode == "checker":
        note += f" with a checkerboard projected on the {ref} from the front"
    note += "; a mirrored map swaps red and non-red sides"
    return write_html(path, [s_vm, t_vm], title=title or f"map {sname} \u2192 {tname}", legend=legend, note=note)


# ----------------------------------------------------------- polyscope
def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view_interactive(shape, target=None, *, landmarks=None, karcher_means=None, point_map=None,
                     landmark_pairs=None, mode: str = "xyz", transfer: str = "pull", axes=None) -> None:
    """Open a polyscope window on one shape (with landmarks) or on a map between two shapes.

    Blocks until the window is closed. Map colours as in
    :func:`ilc.render.render_match` (``axes``: the source's by default); the
    window also offers polyscope's own checkerboard in checker mode.

    Raises
    ------
    NoDisplayError (an IlcError)
        No display (``DISPLAY`` / ``WAYLAND_DISPLAY`` unset) or polyscope could
        not open a window; the message suggests ``--html``.
    """
    if not has_display():
        raise NoDisplayError("no display to open a window on (DISPLAY/WAYLAND_DISPLAY unset); "
                             "use --html OUT.html to write an interactive page instead")
    # validate everything before opening a window
    if target is None:
        axes = render.shape_axes(shape.vertices, axes)
        idx, km = render.landmark_points(shape, landmarks, karcher_means)
    else:
        if point_map is None:
            raise InvalidArgumentError("a map view needs point_map")
        axes = render.shape_axes(shape.vertices, axes)
        sc, tc, suv, tuv = render.map_fields(shape, target, point_map, mode, transfer, axes)
        lp = render.check_pairs(landmark_pairs, shape.n_vertices, target.n_vertices)
    try:
        import polyscope as ps

        ps.set_verbosity(0)
        ps.set_use_prefs_file(False)  # no .polyscope.ini in the working directory
        if not ps.is_initialized():
            ps.init()
    except Exception as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise NoDisplayError(f"could not open a polyscope window ({reason}); "
                             "use --html OUT.html to write an interactive page instead") from None
    ps.remove_all_structures()
    ps.set_ground_plane_mode("shadow_only")
    side_ax, up_ax, depth_ax = render.shape_axes(shape.vertices, axes)
    try:  # home view: up along the up axis, looking at the front (the + side of the depth axis)
        ps.set_up_dir("xyz"[up_ax] + "_up")
        ps.set_front_dir("xyz"[depth_ax] + "_front")
    except Exception:
        pass

    lin = render._srgb_to_linear  # polyscope takes linear colours

    def points(name, positions, colors, radius):
        if len(positions):
            pc = ps.register_point_cloud(name, positions)
            pc.set_radius(radius, relative=False)
            pc.add_color_quantity("colors", lin(colors), enabled=True)

    if target is None:
        m = ps.register_surface_mesh(getattr(shape, "name", "") or "shape", shape.vertices, shape.faces,
                                     smooth_shade=True, color=tuple(lin(render.SURFACE_COLOR)))
        r = render.marker_radius(shape.vertices)
        points("landmarks", shape.vertices[idx], render.landmark_colors(len(idx)), r)
        points("Karcher means", shape.vertices[km], np.broadcast_to(render.KARCHER_COLOR, (len(km), 3)), 0.8 * r)
        if hasattr(landmarks, "score"):
            m.add_scalar_quantity("landmark score", np.asarray(landmarks.score), enabled=False)
    else:
        side = axes[0]
        gap = 1.4 * float(np.ptp(shape.vertices[:, side]) + np.ptp(target.vertices[:, side])) / 2
        shift = np.zeros(3)
        shift[side] = gap + (shape.vertices[:, side].mean() - target.vertices[:, side].mean())
        lc = render.landmark_colors(len(lp))
        for name, shp, col, uv, off, column in (("source", shape, sc, suv, np.zeros(3), 0),
                                                ("target", target, tc, tuv, shift, 1)):
            m = ps.register_surface_mesh(name, shp.vertices + off, shp.faces, smooth_shade=True)
            m.add_color_quantity("map colours", lin(col), enabled=True)
            if uv is not None:
                m.add_parameterization_quantity("checkerboard", uv, viz_style="checker", checker_size=1.0)
            points(f"{name} landmarks", shp.vertices[lp[:, column]] + off, lc,
                   1.15 * render.marker_radius(shp.vertices))
    ps.show()


# ----------------------------------------------------------------- page
_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width,initial-scale=1">
<title>__TITLE__</title>
<style>__CSS__</style></head>
<body>
<div id="head"><span id="title"></span><span id="help">drag: rotate &middot; wheel: zoom &middot; right-drag: pan &middot; double-click / r: reset</span></div>
<div id="stage"><canvas id="gl"></canvas><div id="labels"></div><div id="caps"></div><div id="msg"></div></div>
<div id="foot"><div id="legend"></div><div id="note"></div></div>
<script type="application/json" id="ilc-data">__DATA__</script>
<script>__JS__</script>
</body></html>
"""

_CSS = """
html,body{margin:0;height:100%;background:#fff;font:14px/1.3 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;color:#222;overflow:hidden}
body{display:flex;flex-direction:column}
#head{padding:8px 14px 4px;display:flex;justify-content:space-between;align-items:baseline;gap:16px}
#title{font-weight:700;font-size:17px}
#help{color:#888;font-size:12px;white-space:nowrap}
#stage{position:relative;flex:1;min-height:120px}
#gl{position:absolute;inset:0;width:100%;height:100%;display:block;touch-action:none;cursor:grab}
#labels,#caps{position:absolute;inset:0;pointer-events:none;overflow:hidden}
.lab{position:absolute;transform:translate(-50%,-50%);font-weight:700;font-size:15px;text-shadow:0 0 3px #fff,0 0 3px #fff,0 0 2px #fff,0 0 1px #fff;white-space:nowrap}
.lab.mean{font-size:12px;color:#222}
.lab.hidden{opacity:.28}
.cap{position:absolute;top:4px;transform:translateX(-50%);color:#444;font-size:13px;white-space:nowrap;background:rgba(255,255,255,.7);padding:0 4px}
#msg{position:absolute;inset:0;display:none;align-items:center;justify-content:center;color:#a00;font-size:16px}
#foot{padding:4px 14px 8px;text-align:center}
#legend span.it{display:inline-block;margin:2px 10px;white-space:nowrap}
#legend i{display:inline-block;width:12px;height:12px;border-radius:50%;margin-right:5px;vertical-align:-1px;border:1px solid #fff;box-shadow:0 0 0 1px #bbb}
#note{color:#777;font-size:12px;margin-top:2px}
"""

_JS = r"""
(function(){
"use strict";
var D = JSON.parse(document.getElementById('ilc-data').textContent);
document.getElementById('title').textContent = D.title || '';
var leg = document.getElementById('legend');
D.legend.forEach(function(e){
  var s = document.createElement('span'); s.className = 'it';
  var i = document.createElement('i'); i.style.background = e.c; s.appendChild(i);
  s.appendChild(document.createTextNode(e.text)); leg.appendChild(s);
});
document.getElementById('note').textContent = D.note || '';
var canvas = document.getElementById('gl'), stage = document.getElementById('stage');
function fail(m){ var e = document.getElementById('msg'); e.textContent = m; e.style.display = 'flex'; }
var opts = {antialias:true, preserveDrawingBuffer:true, alpha:false};
var gl = canvas.getContext('webgl2', opts), gl2 = !!gl;
if (!gl) gl = canvas.getContext('webgl', opts) || canvas.getContext('experimental-webgl', opts);
if (!gl) { fail('WebGL is not available in this browser.'); return; }
var need32 = D.meshes.some(function(m){ return m.index32; });
if (need32 && !gl2 && !gl.getExtension('OES_element_index_uint')) { fail('This browser cannot draw meshes with more than 65535 vertices.'); return; }

function bytes(b64){ var s = atob(b64), n = s.length, u = new Uint8Array(n); for (var i = 0; i < n; i++) u[i] = s.charCodeAt(i); return u; }
function f32(b64){ return new Float32Array(bytes(b64).buffer); }

var VS = 'attribute vec3 aP;attribute vec3 aN;attribute vec3 aC;attribute vec2 aT;' +
  'uniform mat4 uMV;uniform mat4 uPr;uniform mat3 uNm;varying vec3 vN;varying vec3 vC;varying vec3 vP;varying vec2 vT;' +
  'void main(){vec4 p=uMV*vec4(aP,1.0);vP=p.xyz;vN=uNm*aN;vC=aC;vT=aT;gl_Position=uPr*p;}';
var FS = 'precision highp float;varying vec3 vN;varying vec3 vC;varying vec3 vP;varying vec2 vT;uniform float uChk;uniform float uDark;' +
  'void main(){vec3 n=normalize(vN);vec3 v=normalize(-vP);if(dot(n,v)<0.0)n=-n;' +
  'vec3 L=normalize(vec3(-0.35,0.45,1.0));vec3 F=normalize(vec3(0.6,-0.3,1.0));' +
  'float d=0.66*max(dot(n,L),0.0)+0.20*max(dot(n,F),0.0);vec3 h=normalize(L+v);' +
  'float s=0.14*pow(max(dot(n,h),0.0),48.0);float r=0.08*pow(1.0-max(dot(n,v),0.0),3.0);vec3 c=vC;' +
  'if(uChk>0.5){float q=mod(floor(vT.x)+floor(vT.y),2.0);if(q<0.5)c*=uDark;}' +
  'gl_FragColor=vec4(min(c*(0.30+d)+s+r,vec3(1.0)),1.0);}';
function sh(t, src){ var s = gl.createShader(t); gl.shaderSource(s, src); gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s)); return s; }
var prog = gl.createProgram();
try { gl.attachShader(prog, sh(gl.VERTEX_SHADER, VS)); gl.attachShader(prog, sh(gl.FRAGMENT_SHADER, FS)); }
catch (e) { fail('WebGL shader error: ' + e.message); return; }
gl.linkProgram(prog); gl.useProgram(prog);
var A = {P:gl.getAttribLocation(prog,'aP'), N:gl.getAttribLocation(prog,'aN'), C:gl.getAttribLocation(prog,'aC'), T:gl.getAttribLocation(prog,'aT')};
var U = {MV:gl.getUniformLocation(prog,'uMV'), Pr:gl.getUniformLocation(prog,'uPr'), Nm:gl.getUniformLocation(prog,'uNm'),
         Chk:gl.getUniformLocation(prog,'uChk'), Dark:gl.getUniformLocation(prog,'uDark')};

function buf(target, data){ var b = gl.createBuffer(); gl.bindBuffer(target, b); gl.bufferData(target, data, gl.STATIC_DRAW); return b; }
function normals(P, I){
  var n = P.length / 3, N = new Float32Array(P.length);
  for (var k = 0; k < I.length; k += 3) {
    var a = 3*I[k], b = 3*I[k+1], c = 3*I[k+2];
    var ux = P[b]-P[a], uy = P[b+1]-P[a+1], uz = P[b+2]-P[a+2], vx = P[c]-P[a], vy = P[c+1]-P[a+1], vz = P[c+2]-P[a+2];
    var x = uy*vz-uz*vy, y = uz*vx-ux*vz, z = ux*vy-uy*vx;
    N[a]+=x; N[a+1]+=y; N[a+2]+=z; N[b]+=x; N[b+1]+=y; N[b+2]+=z; N[c]+=x; N[c+1]+=y; N[c+2]+=z;
  }
  for (var i = 0; i < n; i++) { var l = Math.hypot(N[3*i], N[3*i+1], N[3*i+2]) || 1; N[3*i]/=l; N[3*i+1]/=l; N[3*i+2]/=l; }
  return N;
}
function icosphere(){
  var t = (1+Math.sqrt(5))/2, V = [[-1,t,0],[1,t,0],[-1,-t,0],[1,-t,0],[0,-1,t],[0,1,t],[0,-1,-t],[0,1,-t],[t,0,-1],[t,0,1],[-t,0,-1],[-t,0,1]];
  var F = [[0,11,5],[0,5,1],[0,1,7],[0,7,10],[0,10,11],[1,5,9],[5,11,4],[11,10,2],[10,7,6],[7,1,8],[3,9,4],[3,4,2],[3,2,6],[3,6,8],[3,8,9],[4,9,5],[2,4,11],[6,2,10],[8,6,7],[9,8,1]];
  V = V.map(function(p){ var l = Math.hypot(p[0],p[1],p[2]); return [p[0]/l,p[1]/l,p[2]/l]; });
  for (var s = 0; s < 2; s++) {
    var cache = {}, NF = [];
    var mid = function(a, b){ var k = a < b ? a+'_'+b : b+'_'+a; if (cache[k] === undefined) {
      var p = [V[a][0]+V[b][0], V[a][1]+V[b][1], V[a][2]+V[b][2]], l = Math.hypot(p[0],p[1],p[2]);
      V.push([p[0]/l,p[1]/l,p[2]/l]); cache[k] = V.length-1; } return cache[k]; };
    F.forEach(function(f){ var ab = mid(f[0],f[1]), bc = mid(f[1],f[2]), ca = mid(f[2],f[0]);
      NF.push([f[0],ab,ca],[f[1],bc,ab],[f[2],ca,bc],[ab,bc,ca]); });
    F = NF;
  }
  return {V:V, F:F};
}
var SPH = icosphere();
var labelsDiv = document.getElementById('labels'), capsDiv = document.getElementById('caps');

var meshes = D.meshes.map(function(m){
  var P = f32(m.positions), raw = bytes(m.faces);
  var I = m.index32 ? new Uint32Array(raw.buffer) : new Uint16Array(raw.buffer);
  var C8 = bytes(m.colors), C = new Float32Array(C8.length);
  for (var i = 0; i < C8.length; i++) C[i] = C8[i] / 255;
  var T = m.uv ? f32(m.uv) : new Float32Array(2 * m.n);
  var g = {P:P, I:I, pb:buf(gl.ARRAY_BUFFER, P), nb:buf(gl.ARRAY_BUFFER, normals(P, I)), cb:buf(gl.ARRAY_BUFFER, C),
           tb:buf(gl.ARRAY_BUFFER, T), ib:buf(gl.ELEMENT_ARRAY_BUFFER, I), count:I.length,
           type: m.index32 ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT, chk: !!m.uv, basis:m.basis, pts:m.points, labs:[]};
  // marker spheres, one buffer
  var nv = SPH.V.length, np = m.points.length;
  if (np) {
    var SP = new Float32Array(3*nv*np), SN = new Float32Array(3*nv*np), SC = new Float32Array(3*nv*np), ST = new Float32Array(2*nv*np);
    var big = nv*np > 65535, SI = big ? new Uint32Array(3*SPH.F.length*np) : new Uint16Array(3*SPH.F.length*np);
    if (big && !gl2) gl.getExtension('OES_element_index_uint');
    m.points.forEach(function(p, k){
      var r = m.radius * p.r;
      for (var i = 0; i < nv; i++) { var o = 3*(k*nv+i);
        for (var j = 0; j < 3; j++) { SP[o+j] = p.p[j] + r*SPH.V[i][j]; SN[o+j] = SPH.V[i][j]; SC[o+j] = p.rgb[j]; } }
      SPH.F.forEach(function(f, q){ var o = 3*(k*SPH.F.length+q); SI[o] = k*nv+f[0]; SI[o+1] = k*nv+f[1]; SI[o+2] = k*nv+f[2]; });
      var d = document.createElement('div'); d.className = 'lab' + (p.kind === 'mean' ? ' mean' : '');
      d.textContent = p.label; if (p.kind !== 'mean') d.style.color = p.c; labelsDiv.appendChild(d); g.labs.push(d);
    });
    g.sph = {pb:buf(gl.ARRAY_BUFFER, SP), nb:buf(gl.ARRAY_BUFFER, SN), cb:buf(gl.ARRAY_BUFFER, SC), tb:buf(gl.ARRAY_BUFFER, ST),
             ib:buf(gl.ELEMENT_ARRAY_BUFFER, SI), count:SI.length, type: big ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT};
  }
  var cap = document.createElement('div'); cap.className = 'cap'; cap.textContent = m.caption || ''; capsDiv.appendChild(cap); g.cap = cap;
  return g;
});

// ---- camera state: R (user rotation, row-major 3x3, applied after each mesh's basis), zoom, pan
var FOV = 24 * Math.PI / 180, R, zoom, pan;
function reset(){ R = [1,0,0, 0,1,0, 0,0,1]; zoom = 1; pan = [0, 0]; }
reset();
function mul3(a, b){ var c = new Array(9);
  for (var i = 0; i < 3; i++) for (var j = 0; j < 3; j++) c[3*i+j] = a[3*i]*b[j] + a[3*i+1]*b[3+j] + a[3*i+2]*b[6+j]; return c; }
function rot(axis, ang){ var x = axis[0], y = axis[1], z = axis[2], c = Math.cos(ang), s = Math.sin(ang), t = 1-c;
  return [t*x*x+c, t*x*y-s*z, t*x*z+s*y, t*x*y+s*z, t*y*y+c, t*y*z-s*x, t*x*z-s*y, t*y*z+s*x, t*z*z+c]; }
function basisOf(g){ var b = g.basis; return [b[0][0],b[0][1],b[0][2], b[1][0],b[1][1],b[1][2], b[2][0],b[2][1],b[2][2]]; }
function fitDist(g, aspect){
  // distance at which the mesh, in its initial view, fills the viewport with a margin
  var M = basisOf(g), P = g.P, ty = Math.tan(FOV/2) * 0.84, tx = ty * aspect, d = 0;
  for (var i = 0; i < P.length; i += 3) {
    var x = M[0]*P[i]+M[1]*P[i+1]+M[2]*P[i+2], y = M[3]*P[i]+M[4]*P[i+1]+M[5]*P[i+2], z = M[6]*P[i]+M[7]*P[i+1]+M[8]*P[i+2];
    d = Math.max(d, z + Math.abs(x)/tx, z + Math.abs(y)/ty);
  }
  return d;
}
function persp(aspect, near, far){ var f = 1/Math.tan(FOV/2);
  return [f/aspect,0,0,0, 0,f,0,0, 0,0,(far+near)/(near-far),-1, 0,0,2*far*near/(near-far),0]; }

var W = 0, H = 0, dpr = 1;
function resize(){
  dpr = window.devicePixelRatio || 1;
  var w = stage.clientWidth, h = stage.clientHeight;
  if (w !== W || h !== H) { W = w; H = h; canvas.width = Math.max(1, Math.round(w*dpr)); canvas.height = Math.max(1, Math.round(h*dpr));
    meshes.forEach(function(g){ g.fit = null; }); }
}
function bindDraw(o, chk){
  gl.bindBuffer(gl.ARRAY_BUFFER, o.pb); gl.enableVertexAttribArray(A.P); gl.vertexAttribPointer(A.P, 3, gl.FLOAT, false, 0, 0);
  gl.bindBuffer(gl.ARRAY_BUFFER, o.nb); gl.enableVertexAttribArray(A.N); gl.vertexAttribPointer(A.N, 3, gl.FLOAT, false, 0, 0);
  gl.bindBuffer(gl.ARRAY_BUFFER, o.cb); gl.enableVertexAttribArray(A.C); gl.vertexAttribPointer(A.C, 3, gl.FLOAT, false, 0, 0);
  if (A.T >= 0) { gl.bindBuffer(gl.ARRAY_BUFFER, o.tb); gl.enableVertexAttribArray(A.T); gl.vertexAttribPointer(A.T, 2, gl.FLOAT, false, 0, 0); }
  gl.uniform1f(U.Chk, chk ? 1 : 0);
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, o.ib); gl.drawElements(gl.TRIANGLES, o.count, o.type, 0);
}
function occluded(g, p, eye){
  // ray from the eye to the front of the marker: does it hit the surface first?
  var P = g.P, I = g.I, dx = p[0]-eye[0], dy = p[1]-eye[1], dz = p[2]-eye[2], L = Math.hypot(dx, dy, dz);
  var back = 1.2 * g.r0 / L, ox = eye[0], oy = eye[1], oz = eye[2];
  for (var k = 0; k < I.length; k += 3) {
    var a = 3*I[k], b = 3*I[k+1], c = 3*I[k+2];
    var e1x = P[b]-P[a], e1y = P[b+1]-P[a+1], e1z = P[b+2]-P[a+2], e2x = P[c]-P[a], e2y = P[c+1]-P[a+1], e2z = P[c+2]-P[a+2];
    var px = dy*e2z-dz*e2y, py = dz*e2x-dx*e2z, pz = dx*e2y-dy*e2x, det = e1x*px+e1y*py+e1z*pz;
    if (det > -1e-12 && det < 1e-12) continue;
    var inv = 1/det, tx = ox-P[a], ty = oy-P[a+1], tz = oz-P[a+2], u = (tx*px+ty*py+tz*pz)*inv;
    if (u < 0 || u > 1) continue;
    var qx = ty*e1z-tz*e1y, qy = tz*e1x-tx*e1z, qz = tx*e1y-ty*e1x, v = (dx*qx+dy*qy+dz*qz)*inv;
    if (v < 0 || u+v > 1) continue;
    var t = (e2x*qx+e2y*qy+e2z*qz)*inv;
    if (t > 1e-6 && t < 1 - back) return true;
  }
  return false;
}
var pending = false;
function draw(){
  pending = false; resize();
  var n = meshes.length, vw = canvas.width / n, vh = canvas.height;
  gl.enable(gl.DEPTH_TEST); gl.enable(gl.SCISSOR_TEST);
  gl.clearColor(1, 1, 1, 1);
  gl.uniform1f(U.Dark, D.dark);
  meshes.forEach(function(g, k){
    var x0 = Math.round(k*vw), x1 = Math.round((k+1)*vw), aspect = (x1-x0) / vh;
    gl.viewport(x0, 0, x1-x0, vh); gl.scissor(x0, 0, x1-x0, vh); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    if (!g.fit) g.fit = fitDist(g, aspect);
    g.r0 = D.meshes[k].radius;
    var dist = g.fit * zoom, Rm = mul3(R, basisOf(g));
    var tx = pan[0] * dist, ty = pan[1] * dist;
    var MV = [Rm[0],Rm[3],Rm[6],0, Rm[1],Rm[4],Rm[7],0, Rm[2],Rm[5],Rm[8],0, tx,ty,-dist,1];
    var near = Math.max(dist - 3, dist * 0.02), Pr = persp(aspect, near, dist + 3);
    gl.uniformMatrix4fv(U.MV, false, MV); gl.uniformMatrix4fv(U.Pr, false, Pr);
    gl.uniformMatrix3fv(U.Nm, false, [Rm[0],Rm[3],Rm[6], Rm[1],Rm[4],Rm[7], Rm[2],Rm[5],Rm[8]]);
    bindDraw(g, g.chk);
    if (g.sph) bindDraw(g.sph, false);
    // labels: project, place outward from the centre, dim when hidden
    var eyeC = [-tx, -ty, dist], eye = [Rm[0]*eyeC[0]+Rm[3]*eyeC[1]+Rm[6]*eyeC[2], Rm[1]*eyeC[0]+Rm[4]*eyeC[1]+Rm[7]*eyeC[2], Rm[2]*eyeC[0]+Rm[5]*eyeC[1]+Rm[8]*eyeC[2]];
    var f = 1/Math.tan(FOV/2), cssW = (x1-x0)/dpr, cssH = vh/dpr, cssX = x0/dpr;
    function scr(p){ var x = Rm[0]*p[0]+Rm[1]*p[1]+Rm[2]*p[2]+tx, y = Rm[3]*p[0]+Rm[4]*p[1]+Rm[5]*p[2]+ty, z = Rm[6]*p[0]+Rm[7]*p[1]+Rm[8]*p[2]-dist;
      return [cssX + (0.5 + 0.5*f/aspect*x/(-z))*cssW, (0.5 - 0.5*f*y/(-z))*cssH, -z]; }
    var c0 = scr([0,0,0]);
    g.cap.style.left = (cssX + cssW/2) + 'px';
    g.pts.forEach(function(p, i){
      var s = scr(p.p), dx = s[0]-c0[0], dy = s[1]-c0[1], l = Math.hypot(dx, dy) || 1, off = 16;
      if (p.kind === 'mean') { dx = 0.8; dy = -0.6; l = 1; }
      var lab = g.labs[i], X = s[0] + off*dx/l, Y = s[1] + off*dy/l;
      var inside = s[2] > 0 && X > cssX && X < cssX + cssW && Y > 0 && Y < cssH;
      lab.style.display = inside ? '' : 'none';
      lab.style.left = X + 'px'; lab.style.top = Y + 'px';
      if (inside) lab.classList.toggle('hidden', occluded(g, p.p, eye));
    });
  });
}
function redraw(){ if (!pending) { pending = true; requestAnimationFrame(draw); } }

// ---- interaction
var drag = null;
canvas.addEventListener('contextmenu', function(e){ e.preventDefault(); });
canvas.addEventListener('pointerdown', function(e){ drag = {x:e.clientX, y:e.clientY, pan: e.button === 2 || e.shiftKey};
  canvas.setPointerCapture(e.pointerId); canvas.style.cursor = 'grabbing'; });
canvas.addEventListener('pointermove', function(e){
  if (!drag) return;
  var dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag.x = e.clientX; drag.y = e.clientY;
  if (drag.pan) { var s = 2*Math.tan(FOV/2) / H; pan[0] += dx*s; pan[1] -= dy*s; }
  else { var k = 4 / Math.max(H, 1);
    if (dx) R = mul3(rot([0,1,0], dx*k), R);
    if (dy) R = mul3(rot([1,0,0], dy*k), R); }
  redraw();
});
function up(e){ drag = null; canvas.style.cursor = 'grab'; }
canvas.addEventListener('pointerup', up); canvas.addEventListener('pointercancel', up);
canvas.addEventListener('wheel', function(e){ e.preventDefault();
  zoom = Math.min(20, Math.max(0.05, zoom * Math.exp(e.deltaY * (e.deltaMode === 1 ? 0.05 : 0.0015)))); redraw(); }, {passive:false});
canvas.addEventListener('dblclick', function(){ reset(); redraw(); });
window.addEventListener('keydown', function(e){ if (e.key === 'r' || e.key === 'R') { reset(); redraw(); } });
window.addEventListener('resize', redraw);
draw();
})();
"""
