//! The interactive 3D view of `report.html`: the trajectory (Sim(3)-aligned to the ground
//! truth when there is one), the ground truth and the map points, drawn on a canvas by a few
//! lines of inline script (no library, no network). Drag to turn, wheel to zoom, the slider
//! (or `report.html#frame=N`) to scrub: the trajectory so far and the camera at that frame.

use base64::Engine as _;
use monocle_eval::Similarity;
use monocle_pipeline::WorldFromCamera;
use nalgebra::{Point3, Vector3};

/// At most this many map points are drawn (every k-th landmark beyond it): about 0.5 MB of
/// page, and a redraw that keeps up with the mouse.
pub const MAX_POINTS: usize = 30_000;

/// What the view shows, in the reference's coordinates when there is one.
pub struct View<'a> {
    pub poses: &'a [WorldFromCamera],
    pub landmarks: &'a [Point3<f64>],
    pub ground_truth: Option<&'a [WorldFromCamera]>,
    /// Estimate → reference (the ATE's), if there is a ground truth.
    pub alignment: Option<Similarity>,
}

/// Little-endian f32s, base64: what the script reads into a `Float32Array`.
fn floats(values: impl Iterator<Item = f64>) -> String {
    let bytes: Vec<u8> = values.flat_map(|v| (v as f32).to_le_bytes()).collect();
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// The view's section of the report.
pub fn section(view: &View) -> String {
    let align = view.alignment.unwrap_or_else(Similarity::identity);
    let est = floats(view.poses.iter().flat_map(|p| {
        let c = align.apply(&Point3::from(*p.translation()));
        // The camera's optical axis (its z) in the world.
        let forward = align.rotation * (p.rotation() * Vector3::z());
        [c.x, c.y, c.z, forward.x, forward.y, forward.z]
    }));
    let gt = view.ground_truth.map(|g| {
        floats(g.iter().flat_map(|p| {
            let t = p.translation();
            [t.x, t.y, t.z]
        }))
    });
    let stride = view.landmarks.len().div_ceil(MAX_POINTS).max(1);
    let map = floats(view.landmarks.iter().step_by(stride).flat_map(|l| {
        let p = align.apply(l);
        [p.x, p.y, p.z]
    }));
    let last = view.poses.len().saturating_sub(1);
    let gt_attr = gt.map_or(String::new(), |g| format!(" data-gt=\"{g}\""));
    format!(
        "<h2>3D view</h2>\n<div id=\"view3d\" data-status=\"loading\" data-est=\"{est}\" data-map=\"{map}\"{gt_attr}>\
<canvas width=\"900\" height=\"560\" style=\"border:1px solid #ddd;cursor:grab;max-width:100%\"></canvas><br>\
<input type=\"range\" min=\"0\" max=\"{last}\" value=\"{last}\" style=\"width:760px;max-width:80%\"> <span class=\"frame\"></span>\
<p>Trajectory{} in red up to the frame on the slider, the camera there in blue with its optical axis; {}map points in grey{}. Drag to turn, wheel to zoom.</p></div>\n<script>{SCRIPT}</script>\n",
        if view.alignment.is_some() { " (Sim(3)-aligned)" } else { "" },
        if stride > 1 { format!("every {stride}th of the ") } else { String::new() },
        if view.ground_truth.is_some() { ", ground truth in black" } else { "" },
    )
}

/// The viewer: an orbit camera around the trajectory's centre, perspective, painter-free
/// (points, two polylines and a marker need no depth order).
const SCRIPT: &str = r#"
(function () {
  var el = document.getElementById('view3d');
  window.addEventListener('error', function (e) { el.dataset.status = 'error: ' + e.message; });
  function f32(b) {
    var s = atob(b), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return new Float32Array(u.buffer);
  }
  var E = f32(el.dataset.est), M = f32(el.dataset.map), G = el.dataset.gt ? f32(el.dataset.gt) : null;
  var n = E.length / 6, cv = el.querySelector('canvas'), ctx = cv.getContext('2d');
  var slider = el.querySelector('input'), label = el.querySelector('.frame');
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  function grow(a, step) {
    for (var i = 0; i + 2 < a.length; i += step)
      for (var k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], a[i + k]); hi[k] = Math.max(hi[k], a[i + k]); }
  }
  grow(E, 6); if (G) grow(G, 3);
  var c = [0, 1, 2].map(function (k) { return isFinite(lo[k]) ? (lo[k] + hi[k]) / 2 : 0; });
  var r = Math.max(1e-6, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2 || 1);
  // The first camera's frame: x right, y down, z forward; "up" on screen is -y.
  var yaw = -0.7, pitch = 0.6, dist = 3 * r, frame = n - 1;
  var m = /frame=(\d+)/.exec(location.hash);
  if (m) { frame = Math.min(n - 1, +m[1]); slider.value = frame; el.scrollIntoView(); }
  function project(x, y, z) {
    x -= c[0]; y -= c[1]; z -= c[2];
    var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    var x1 = cy * x - sy * z, z1 = sy * x + cy * z;          // turn about the vertical (-y)
    var y2 = cp * y + sp * z1, z2 = -sp * y + cp * z1;       // tilt about the screen's x
    var d = z2 + dist;
    if (d < 1e-3 * dist) return null;
    var f = 0.9 * Math.min(cv.width, cv.height) / (2 * r) * dist / d;
    return [cv.width / 2 + f * x1, cv.height / 2 + f * y2];
  }
  function path(a, step, from, to, colour, width) {
    ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.beginPath();
    var open = false;
    for (var i = from; i < to; i++) {
      var p = project(a[i * step], a[i * step + 1], a[i * step + 2]);
      if (!p) { open = false; continue; }
      if (open) ctx.lineTo(p[0], p[1]); else ctx.moveTo(p[0], p[1]);
      open = true;
    }
    ctx.stroke();
  }
  function draw() {
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, cv.width, cv.height);
    ctx.fillStyle = 'rgba(90,90,90,0.55)';
    for (var i = 0; i + 2 < M.length; i += 3) {
      var p = project(M[i], M[i + 1], M[i + 2]);
      if (p) ctx.fillRect(p[0], p[1], 1.5, 1.5);
    }
    if (G) path(G, 3, 0, G.length / 3, '#111', 1.5);
    path(E, 6, frame, n, 'rgba(220,40,40,0.25)', 1.5);
    path(E, 6, 0, frame + 1, '#d62828', 2.5);
    var k = frame * 6, at = project(E[k], E[k + 1], E[k + 2]);
    var tip = project(E[k] + 0.08 * r * E[k + 3], E[k + 1] + 0.08 * r * E[k + 4], E[k + 2] + 0.08 * r * E[k + 5]);
    if (at) {
      if (tip) { ctx.strokeStyle = '#1d5fd1'; ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(at[0], at[1]); ctx.lineTo(tip[0], tip[1]); ctx.stroke(); }
      ctx.fillStyle = '#1d5fd1'; ctx.beginPath(); ctx.arc(at[0], at[1], 6, 0, 2 * Math.PI); ctx.fill();
    }
    label.textContent = 'frame ' + frame + ' of ' + (n - 1);
  }
  var drag = null;
  cv.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY]; });
  window.addEventListener('mouseup', function () { drag = null; });
  window.addEventListener('mousemove', function (e) {
    if (!drag) return;
    yaw += (e.clientX - drag[0]) * 0.01;
    pitch = Math.max(-1.55, Math.min(1.55, pitch + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY]; draw();
  });
  cv.addEventListener('wheel', function (e) {
    e.preventDefault(); dist = Math.max(0.05 * r, dist * Math.exp(e.deltaY * 0.001)); draw();
  }, { passive: false });
  slider.addEventListener('input', function () { frame = +slider.value; draw(); });
  if (n > 0) draw();
  el.dataset.status = n > 0 ? 'ok' : 'empty';
})();
"#;

#[cfg(test)]
mod tests {
    use nalgebra::Rotation3;

    use super::*;

    #[test]
    fn a_long_run_with_a_large_map_stays_a_small_page() {
        let poses: Vec<WorldFromCamera> = (0..600)
            .map(|i| {
                let t = Vector3::new(0.1 * i as f64, 0.0, 0.02 * i as f64);
                let r = Rotation3::from_euler_angles(0.0, 0.001 * i as f64, 0.0);
                WorldFromCamera::from_parts(r, t)
            })
            .collect();
        let landmarks: Vec<Point3<f64>> = (0..200_000)
            .map(|i| Point3::new(i as f64 * 1e-3, (i % 7) as f64, (i % 13) as f64))
            .collect();
        let html = section(&View {
            poses: &poses,
            landmarks: &landmarks,
            ground_truth: Some(&poses),
            alignment: Some(Similarity::identity()),
        });
        // 600 poses and MAX_POINTS points as base64 f32s, and the script.
        assert!(html.len() < 700_000, "{} bytes", html.len());
        assert!(html.contains("every 7th of the map points"));
        assert!(html.contains("data-gt=\""));
    }
}
