//! The heads-up line, the help and the overlay's colour bar, drawn into the viewer's image
//! (plotters' bitmap backend and the bundled font, as the report's plots).

use super::{TickStats, Viewer, KEYS};
use image::RgbImage;
use plotters::prelude::*;

/// The overlay's colour scale: 0 to this many pixels of displacement error (viridis).
pub const OVERLAY_SCALE_PX: f64 = 1.0;

/// The text to show: the heads-up line (and the message), or the help.
pub fn lines(v: &Viewer, s: &TickStats) -> Vec<String> {
    let st = &v.settings;
    let fps = 1e3 / s.frame_ms.max(1e-6);
    let overlay = match (&v.overlay, v.overlay_fresh(), v.overlay_pending()) {
        (_, _, true) => "overlay: computing".to_string(),
        (Some(o), true, _) => format!("overlay p95 {:.3} px ({:.1} s)", o.p95_px, o.seconds),
        (Some(o), false, _) => format!("last overlay p95 {:.3} px", o.p95_px),
        (None, ..) => match &v.overlay_error {
            Some(e) => format!("overlay failed: {e}"),
            None => "E: error overlay".into(),
        },
    };
    let mut out = vec![
        format!(
            "{fps:.0} fps | frame {:.1} ms | reflection {:.1} ms",
            s.frame_ms, s.reflection_ms
        ),
        format!(
            "{} vertices, {} re-projected | {overlay}",
            s.vertices, s.projected
        ),
        format!(
            "frame {}{} | level {} {:?} | CPVV {} /{} | {:?} | {} {} | {:?}",
            v.frame,
            if v.playing { " >" } else { "" },
            st.base_level,
            st.rule,
            if st.cpvv { "on" } else { "off" },
            st.refresh_every,
            st.occlusion,
            st.solver.name(),
            st.precision.name(),
            v.mode,
        ),
        v.device_name(),
    ];
    if let Some(m) = v.message() {
        out.push(m.to_string());
    }
    if v.hud == 1 {
        out.push("drag: orbit | right drag: pan | wheel: zoom".into());
        for (name, _, what) in KEYS {
            out.push(format!("{name:>6}  {what}"));
        }
    }
    out
}

/// Draws `lines` at the top left on a dark band, and the overlay's colour bar when `bar`.
pub fn draw(image: &mut RgbImage, lines: &[String], bar: bool) {
    let (w, h) = image.dimensions();
    let line_h = 15i32;
    // The band darkens what is under it (readable on any scene).
    let band = (lines.len() as i32 * line_h + 6).min(h as i32) as u32;
    for y in 0..band {
        for x in 0..w {
            let p = image.get_pixel_mut(x, y);
            p.0 = p.0.map(|c| c / 3);
        }
    }
    crate::report::plots::font();
    let root = BitMapBackend::with_buffer(image.as_mut(), (w, h)).into_drawing_area();
    let style = ("sans-serif", 12).into_font().color(&WHITE);
    for (k, l) in lines.iter().enumerate() {
        let _ = root.draw(&Text::new(l.as_str(), (6, 3 + k as i32 * line_h), &style));
    }
    if bar && w > 160 && h > 60 {
        let (x0, y0, bw, bh) = (w as i32 - 150, h as i32 - 30, 120, 10);
        for i in 0..bw {
            let c = crate::report::images::viridis(i as f64 / (bw - 1) as f64);
            let _ = root.draw(&Rectangle::new(
                [(x0 + i, y0), (x0 + i + 1, y0 + bh)],
                RGBColor(c[0], c[1], c[2]).filled(),
            ));
        }
        let _ = root.draw(&Text::new("0", (x0, y0 + bh + 2), &style));
        let _ = root.draw(&Text::new(
            format!("{OVERLAY_SCALE_PX} px"),
            (x0 + bw - 24, y0 + bh + 2),
            &style,
        ));
    }
    let _ = root.present();
}
