//! [`SurfacePlot`]: a z(x, y) grid as an isometric 3-D surface, the paper's Fig. 9, with a
//! viridis colour bar.

use super::axis::{nice_step, nice_ticks, tick_label};
use super::doc::{Rect, Svg, Text};
use super::line::Extent;
use super::text::wrap;

/// Viridis colour map (5 stops, linear in sRGB), `t` in [0, 1]; colour-blind safe.
pub fn viridis(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * 4.0;
    let i = (f.floor() as usize).min(3);
    let u = f - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let c = |x: f64, y: f64| (x + (y - x) * u).round().clamp(0.0, 255.0) as u8;
    format!("#{:02x}{:02x}{:02x}", c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

/// Checks a grid: `z.len() == x.len()`, every `z[i].len() == y.len()`, at least 2 × 2, and
/// strictly increasing finite x and y. Returns the finite z extent.
fn grid_extent(x: &[f64], y: &[f64], z: &[Vec<f64>]) -> Option<(f64, f64)> {
    let inc = |v: &[f64]| {
        v.len() >= 2 && v.iter().all(|a| a.is_finite()) && v.windows(2).all(|w| w[1] > w[0])
    };
    if !inc(x) || !inc(y) || z.len() != x.len() || z.iter().any(|r| r.len() != y.len()) {
        return None;
    }
    let mut e = Extent::default();
    for v in z.iter().flatten() {
        if v.is_finite() {
            e.add(*v);
        }
    }
    e.get()
}

/// A vertical colour bar at x from y0 (top) to y1 with ticks and a label above it.
fn colour_bar(s: &mut Svg, x: f64, y0: f64, y1: f64, lo: f64, hi: f64, label: &str) {
    let n = 32;
    let h = (y1 - y0) / n as f64;
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64;
        let top = y1 - (i + 1) as f64 * h;
        s.rect(
            Rect {
                x0: x,
                y0: top,
                x1: x + 14.0,
                y1: top + h + 0.3,
            },
            &viridis(t),
            None,
        );
    }
    s.rect(
        Rect {
            x0: x,
            y0,
            x1: x + 14.0,
            y1,
        },
        "none",
        Some("#000000"),
    );
    let step = nice_step(lo, hi, 5);
    for v in nice_ticks(lo, hi, 5) {
        let py = y1 - (v - lo) / (hi - lo) * (y1 - y0);
        s.line((x + 14.0, py), (x + 18.0, py), "#000000", 1.0, None);
        s.text(&Text::new(x + 20.0, py + 3.5, tick_label(v, step)).size(10.0));
    }
    s.text(&Text::new(x + 7.0, y0 - 8.0, label).size(12.0).middle());
}

fn titles(s: &mut Svg, title: &str, w: f64) -> f64 {
    let lines = if title.is_empty() {
        Vec::new()
    } else {
        wrap(title, 15.0, true, w - 20.0)
    };
    s.title(&lines, w / 2.0, 24.0);
    19.0 * lines.len().saturating_sub(1) as f64
}

fn no_data(s: &mut Svg, w: f64, h: f64) {
    s.text(
        &Text::new(w / 2.0, h / 2.0, "no data")
            .size(14.0)
            .middle()
            .fill("#888888"),
    );
}

/// A z(x, y) grid drawn as an isometric 3-D surface: filled quads ordered back to front
/// (painter's algorithm), coloured by their mean z, with a colour bar. The paper's Fig. 9.
///
/// x increases towards the lower left, y towards the lower right, z upwards. `z[i][j]` is the
/// value at `(x[i], y[j])`; x and y must be strictly increasing. A malformed grid renders a
/// "no data" note.
#[derive(Debug, Clone)]
pub struct SurfacePlot {
    /// Title.
    pub title: String,
    /// x-axis label (e.g. `"E"`).
    pub x_label: String,
    /// y-axis label (e.g. `"EC"`).
    pub y_label: String,
    /// z-axis label (e.g. `"ΔKp"`).
    pub z_label: String,
    /// Grid x values.
    pub x: Vec<f64>,
    /// Grid y values.
    pub y: Vec<f64>,
    /// `z[i][j] = z(x[i], y[j])`.
    pub z: Vec<Vec<f64>>,
    /// Fixed z range (also the colour range); `None`: from the data.
    pub z_range: Option<(f64, f64)>,
    /// Image width, px.
    pub width: f64,
    /// Image height, px.
    pub height: f64,
}

impl SurfacePlot {
    /// A 490 × 420 px surface plot (two fit side by side in a 1000 px report column).
    pub fn new(title: impl Into<String>, x: Vec<f64>, y: Vec<f64>, z: Vec<Vec<f64>>) -> Self {
        SurfacePlot {
            title: title.into(),
            x_label: "x".into(),
            y_label: "y".into(),
            z_label: "z".into(),
            x,
            y,
            z,
            z_range: None,
            width: 490.0,
            height: 420.0,
        }
    }
    /// Sets the three axis labels.
    pub fn labels(
        mut self,
        x: impl Into<String>,
        y: impl Into<String>,
        z: impl Into<String>,
    ) -> Self {
        self.x_label = x.into();
        self.y_label = y.into();
        self.z_label = z.into();
        self
    }
    /// Fixes the z (and colour) range.
    pub fn z_range(mut self, lo: f64, hi: f64) -> Self {
        self.z_range = Some((lo, hi));
        self
    }

    /// Renders the surface as a complete SVG document.
    pub fn render(&self) -> String {
        let (w, h) = (self.width.max(200.0), self.height.max(150.0));
        let mut s = Svg::new(w, h);
        let extra = titles(&mut s, &self.title, w);
        let Some(data) = grid_extent(&self.x, &self.y, &self.z) else {
            no_data(&mut s, w, h);
            return s.finish();
        };
        let (zlo, zhi) = match self.z_range {
            Some((a, b)) if a.is_finite() && b.is_finite() && b > a => (a, b),
            _ if data.1 > data.0 => data,
            _ => (data.0 - 1.0, data.1 + 1.0),
        };
        let cbar = 64.0;
        let left = 58.0;
        let aw = w - cbar - left - 24.0;
        let ah = h - 60.0 - extra - 64.0;
        let zh = 0.8;
        let cos30 = 3f64.sqrt() / 2.0;
        let sc = (aw / (2.0 * cos30)).min(ah / (1.0 + zh));
        let (a, b, c) = (sc * cos30, sc * 0.5, sc * zh);
        let ox = left + aw / 2.0;
        let oy = 56.0 + extra + c;
        let (x0, x1) = (self.x[0], self.x[self.x.len() - 1]);
        let (y0, y1) = (self.y[0], self.y[self.y.len() - 1]);
        let proj = |u: f64, v: f64, wz: f64| (ox + (u - v) * a, oy + (u + v) * b - wz * c);
        let uu = |x: f64| (x - x0) / (x1 - x0);
        let vv = |y: f64| (y - y0) / (y1 - y0);
        let ww = |z: f64| ((z - zlo) / (zhi - zlo)).clamp(0.0, 1.0);

        // Floor and back edges.
        let floor = [
            proj(0.0, 0.0, 0.0),
            proj(1.0, 0.0, 0.0),
            proj(1.0, 1.0, 0.0),
            proj(0.0, 1.0, 0.0),
        ];
        s.polygon(&floor, "#f4f4f4", Some(("#999999", 1.0)));
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)] {
            s.line(
                proj(u, v, 0.0),
                proj(u, v, 1.0),
                "#bbbbbb",
                1.0,
                Some("3 3"),
            );
        }
        // Quads, far (small u + v) to near.
        let (nx, ny) = (self.x.len(), self.y.len());
        let mut quads: Vec<(f64, usize, usize)> = Vec::with_capacity((nx - 1) * (ny - 1));
        for i in 0..nx - 1 {
            for j in 0..ny - 1 {
                let d = uu(self.x[i]) + uu(self.x[i + 1]) + vv(self.y[j]) + vv(self.y[j + 1]);
                quads.push((d, i, j));
            }
        }
        quads.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)).then(p.2.cmp(&q.2)));
        for (_, i, j) in quads {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let zs: Vec<f64> = corners.iter().map(|&(p, q)| self.z[p][q]).collect();
            if zs.iter().any(|z| !z.is_finite()) {
                continue;
            }
            let mean = zs.iter().sum::<f64>() / 4.0;
            let pts: Vec<(f64, f64)> = corners
                .iter()
                .enumerate()
                .map(|(k, &(p, q))| proj(uu(self.x[p]), vv(self.y[q]), ww(zs[k])))
                .collect();
            let fill = viridis((mean - zlo) / (zhi - zlo));
            s.raw(&quad(&pts, &fill));
        }
        // Axes along the front floor edges and the left vertical edge.
        let e0 = proj(0.0, 1.0, 0.0);
        let e1 = proj(1.0, 1.0, 0.0);
        let e2 = proj(1.0, 0.0, 0.0);
        s.polyline(&[e0, e1, e2], "#000000", 1.0, None);
        let tick = |s: &mut Svg, p: (f64, f64), dx: f64, dy: f64, lab: String, end: bool| {
            s.line(p, (p.0 + dx * 0.5, p.1 + dy * 0.5), "#000000", 1.0, None);
            let t = Text::new(p.0 + dx, p.1 + dy + 3.5, lab).size(10.0);
            s.text(&if end { t.end() } else { t });
        };
        let xstep = nice_step(x0, x1, 6);
        for v in nice_ticks(x0, x1, 6) {
            tick(
                &mut s,
                proj(uu(v), 1.0, 0.0),
                -8.0,
                10.0,
                tick_label(v, xstep),
                true,
            );
        }
        let ystep = nice_step(y0, y1, 6);
        for v in nice_ticks(y0, y1, 6) {
            tick(
                &mut s,
                proj(1.0, vv(v), 0.0),
                8.0,
                10.0,
                tick_label(v, ystep),
                false,
            );
        }
        let zt = proj(0.0, 1.0, 1.0);
        s.line(e0, zt, "#000000", 1.0, None);
        let zstep = nice_step(zlo, zhi, 5);
        for v in nice_ticks(zlo, zhi, 5) {
            // The lowest z tick sits on the floor corner where the x axis starts: leave it out
            // there so the two labels do not overlap.
            if (v - zlo).abs() < 1e-9 * (zhi - zlo) {
                continue;
            }
            tick(
                &mut s,
                proj(0.0, 1.0, ww(v)),
                -8.0,
                0.0,
                tick_label(v, zstep),
                true,
            );
        }
        let xl = proj(0.5, 1.0, 0.0);
        let yl = proj(1.0, 0.5, 0.0);
        s.text(
            &Text::new(xl.0 - 22.0, xl.1 + 34.0, self.x_label.clone())
                .size(13.0)
                .end(),
        );
        s.text(&Text::new(yl.0 + 22.0, yl.1 + 34.0, self.y_label.clone()).size(13.0));
        s.text(
            &Text::new(zt.0, zt.1 - 10.0, self.z_label.clone())
                .size(13.0)
                .middle(),
        );
        colour_bar(
            &mut s,
            w - cbar + 4.0,
            60.0 + extra,
            h - 70.0,
            zlo,
            zhi,
            &self.z_label,
        );
        s.finish()
    }
}

fn quad(pts: &[(f64, f64)], fill: &str) -> String {
    let mut q = String::from("<polygon points=\"");
    for (k, p) in pts.iter().enumerate() {
        if k > 0 {
            q.push(' ');
        }
        q.push_str(&format!("{} {}", super::doc::P(p.0), super::doc::P(p.1)));
    }
    q.push_str(&format!(
        "\" fill=\"{fill}\" stroke=\"#222222\" stroke-width=\"0.4\" stroke-opacity=\"0.6\"/>\n"
    ));
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), "#440154");
        assert_eq!(viridis(1.0), "#fde725");
        assert_eq!(viridis(f64::NAN), "#440154");
    }
}
