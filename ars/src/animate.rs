//! A side-view GIF of a Minitaur episode, drawn from the body poses in its
//! info rows (`info_body_poses = true`): the ground with distance ticks, the
//! chassis, each leg's two chains (hip, knee, foot) and the push arrows.

use std::path::Path;

use plotters::prelude::*;

use crate::plot::register_font;

/// Chassis half length and half height in its frame (m).
const CHASSIS: (f64, f64) = (0.165, 0.035);
/// Metres of arrow per newton of push.
const ARROW_PER_NEWTON: f64 = 0.004;
const LEGS: [&str; 4] = ["front_left", "back_left", "front_right", "back_right"];

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    // v' = v + 2 w (u x v) + 2 u x (u x v), q = (x, y, z, w)
    let (u, w) = ([q[0], q[1], q[2]], q[3]);
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [v[0] + w * t[0] + ut[0], v[1] + w * t[1] + ut[1], v[2] + w * t[2] + ut[2]]
}

/// Writes `out` from the info rows; one frame every `every` control steps.
pub fn animate(out: &Path, keys: &[String], rows: &[Vec<f32>], dt: f64, every: usize) -> Result<(), String> {
    register_font();
    let ix = |k: &str| {
        keys.iter().position(|x| x == k).ok_or_else(|| format!("info has no {k:?}: run with info_body_poses=true"))
    };
    let get = |row: &[f32], k: &str| -> Result<f64, String> { Ok(f64::from(row[ix(k)?])) };
    let every = every.max(1);
    let delay = ((every as f64 * dt) * 1000.0).round().max(10.0) as u32;
    let e = |err: &dyn std::fmt::Display| format!("{}: {err}", out.display());
    let root = BitMapBackend::gif(out, (640, 320), delay).map_err(|x| e(&x))?.into_drawing_area();
    for (k, row) in rows.iter().enumerate().step_by(every) {
        let cx = get(row, "pose_chassis_px")?;
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .margin(6)
            .build_cartesian_2d((cx - 0.5)..(cx + 0.5), -0.05..0.45)
            .map_err(|x| e(&x))?;
        // Ground and a tick every 10 cm, so forward motion shows.
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(cx - 0.6, 0.0), (cx + 0.6, 0.0)],
                BLACK.stroke_width(2),
            )))
            .map_err(|x| e(&x))?;
        let first = ((cx - 0.6) * 10.0).floor() as i64;
        let ticks = (first..first + 13)
            .map(|i| PathElement::new(vec![(i as f64 / 10.0, 0.0), (i as f64 / 10.0, -0.02)], BLACK));
        chart.draw_series(ticks).map_err(|x| e(&x))?;
        // Legs: far side (left) grey, near side (right) dark.
        for (l, leg) in LEGS.iter().enumerate() {
            let colour = if l < 2 { RGBColor(150, 150, 150) } else { RGBColor(30, 30, 30) };
            let foot = (get(row, &format!("foot_{l}_x"))?, get(row, &format!("foot_{l}_z"))?);
            for m in ["L", "R"] {
                let hip =
                    (get(row, &format!("pose_upper_{leg}_{m}_px"))?, get(row, &format!("pose_upper_{leg}_{m}_pz"))?);
                let knee =
                    (get(row, &format!("pose_lower_{leg}_{m}_px"))?, get(row, &format!("pose_lower_{leg}_{m}_pz"))?);
                chart
                    .draw_series(std::iter::once(PathElement::new(vec![hip, knee, foot], colour.stroke_width(3))))
                    .map_err(|x| e(&x))?;
            }
        }
        // Chassis as its rotated box, projected on x-z.
        let q = ["qx", "qy", "qz", "qw"].map(|c| get(row, &format!("pose_chassis_{c}")).unwrap_or(0.0));
        let centre = [cx, get(row, "pose_chassis_py")?, get(row, "pose_chassis_pz")?];
        let corners: Vec<(f64, f64)> = [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)]
            .iter()
            .map(|(sx, sz)| {
                let p = rotate(q, [sx * CHASSIS.0, 0.0, sz * CHASSIS.1]);
                (centre[0] + p[0], centre[2] + p[2])
            })
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(corners, RGBColor(31, 119, 180).mix(0.8))))
            .map_err(|x| e(&x))?;
        let (px, pz) = (get(row, "push_x")?, get(row, "push_z")?);
        if px != 0.0 || pz != 0.0 {
            let tip = (centre[0] + px * ARROW_PER_NEWTON, centre[2] + pz * ARROW_PER_NEWTON);
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(centre[0], centre[2]), tip], RED.stroke_width(3))))
                .map_err(|x| e(&x))?;
            chart.draw_series(std::iter::once(Circle::new(tip, 4, RED.filled()))).map_err(|x| e(&x))?;
        }
        let label = format!(
            "t {:5.2} s   target {:.2} m/s   speed {:.2} m/s",
            (k + 1) as f64 * dt,
            get(row, "target_speed")?,
            get(row, "forward_speed")?
        );
        root.draw(&Text::new(label, (12, 10), ("sans-serif", 16))).map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    Ok(())
}
