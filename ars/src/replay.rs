//! A Minitaur episode as one self-contained HTML file (`pmtg-ars eval
//! --html`): the robot in 3D with three.js inlined (r170 from npm, MIT), play,
//! pause, scrubbing and speed, and the speed-profile and TG-parameter plots
//! with a cursor. The page and its assets are the Python client's
//! (`client-py/src/pmtg_client/_replay`), so both write the same replay.

use std::path::Path;

const TEMPLATE: &str = include_str!("../../client-py/src/pmtg_client/_replay/replay.html");
const THREE: &str = include_str!("../../client-py/src/pmtg_client/_replay/three.module.min.js");
const THREE_LICENSE: &str = include_str!("../../client-py/src/pmtg_client/_replay/three-LICENSE");

/// Keys a replay needs in the info rows (`info_body_poses = true`).
const NEEDED: [&str; 3] = ["pose_chassis_px", "foot_0_x", "push_x"];

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n =
            (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            out.push(if i <= c.len() { char::from(A[((n >> shift) & 63) as usize]) } else { '=' });
        }
    }
    out
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page for info rows `rows` (one per control step, `dt` s apart, with
/// `keys`), drawing every `every`-th row.
pub fn page(keys: &[String], rows: &[Vec<f32>], dt: f64, title: &str, every: usize) -> Result<String, String> {
    let missing: Vec<&str> = NEEDED.into_iter().filter(|k| !keys.iter().any(|x| x == k)).collect();
    if !missing.is_empty() {
        return Err(format!("the trace has no {missing:?}: record it with info_body_poses=true"));
    }
    let every = every.max(1);
    let mut bytes = Vec::with_capacity(rows.len() / every * keys.len() * 4 + 4);
    for row in rows.iter().step_by(every) {
        if row.len() != keys.len() {
            return Err(format!("an info row has {} values for {} keys", row.len(), keys.len()));
        }
        row.iter().for_each(|v| bytes.extend(v.to_le_bytes()));
    }
    if bytes.is_empty() {
        return Err("the episode has no steps".into());
    }
    let data = serde_json::json!({ "keys": keys, "dt": dt * every as f64, "rows_b64": base64(&bytes) }).to_string();
    // One pass over the template, so nothing substituted is substituted again.
    let mut out = String::with_capacity(TEMPLATE.len() + THREE.len() + data.len());
    let mut rest = TEMPLATE;
    while let Some(i) = rest.find("__") {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        let (text, len) = [
            ("__TITLE__", escape_html(title)),
            ("__DATA__", data.clone()),
            ("__THREE_LICENSE__", THREE_LICENSE.to_owned()),
            ("__THREE__", THREE.to_owned()),
        ]
        .into_iter()
        .find(|(p, _)| tail.starts_with(p))
        .map_or_else(|| ("__".to_owned(), 2), |(p, v)| (v, p.len()));
        out.push_str(&text);
        rest = &tail[len..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Writes [`page`] to `out`.
pub fn write(out: &Path, keys: &[String], rows: &[Vec<f32>], dt: f64, title: &str) -> Result<(), String> {
    let html = page(keys, rows, dt, title, 2)?;
    crate::policy::write_atomic(out, html.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_standard_alphabet_and_padding() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn a_page_inlines_three_and_the_data_and_refuses_a_trace_without_poses() {
        let keys: Vec<String> = ["pose_chassis_px", "foot_0_x", "push_x"].map(String::from).to_vec();
        let rows = vec![vec![1.0, 2.0, 3.0]; 5];
        let p = page(&keys, &rows, 0.01, "a <walk>", 2).unwrap();
        assert!(p.contains("a &lt;walk&gt;") && p.contains("\"dt\":0.02") && p.contains("const t=\"170\""));
        // (three.js itself names a global `__THREE__`: the placeholder is the tag's whole content.)
        assert!(!p.contains("__DATA__") && !p.contains("id=\"three-module\">__THREE__<"));
        let e = page(&keys[..1], &[vec![0.0]], 0.01, "x", 1).unwrap_err();
        assert!(e.contains("foot_0_x") && e.contains("info_body_poses"), "{e}");
    }
}
