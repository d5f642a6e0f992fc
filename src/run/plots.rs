//! The run's plots, for a person to read at a glance (issue 18): `elevations.png`, a panel of
//! the tank motion above one panel per interface (deviation from rest in mm, every probe, the
//! linear modal model dashed beside the MPS), and `loads.png`, the motion above F_x, F_z and
//! M_y (deviation from rest, MPS and modal model). All panels share the time axis. Each PNG
//! carries its panel count and titles in tEXt chunks (`slosh:panels`, `slosh:titles`), which
//! the tests read back.

use super::Series;
use plotters::prelude::*;
use std::path::Path;

type Error = Box<dyn std::error::Error>;

/// One line of a panel: label, points, dashed (the modal model) or solid (the MPS).
struct Line {
    label: String,
    pts: Vec<(f64, f64)>,
    dashed: bool,
    colour: usize,
}

struct Panel {
    title: String,
    unit: String,
    lines: Vec<Line>,
}

fn finite(t: &[f64], y: impl Iterator<Item = f64>) -> Vec<(f64, f64)> {
    t.iter().copied().zip(y).filter(|(_, v)| v.is_finite()).collect()
}

/// The motion panel: roll (degrees) and the world displacement of the tank origin (mm).
fn motion_panel(s: &Series) -> Panel {
    let t: Vec<f64> = s.t.clone();
    let col = |k: usize, scale: f64| finite(&t, s.motion.iter().map(move |m| m[k] * scale));
    Panel {
        title: "tank motion".into(),
        unit: "deg / mm".into(),
        lines: vec![
            Line {
                label: "roll (deg)".into(),
                pts: col(2, 180.0 / std::f64::consts::PI),
                dashed: false,
                colour: 0,
            },
            Line {
                label: "origin x (mm)".into(),
                pts: col(0, 1e3),
                dashed: false,
                colour: 1,
            },
            Line {
                label: "origin z (mm)".into(),
                pts: col(1, 1e3),
                dashed: false,
                colour: 2,
            },
        ],
    }
}

/// elevations.png: the motion, then one panel per interface.
pub fn elevations(path: &Path, s: &Series, interfaces: &[String], rest: &[f64]) -> Result<(), Error> {
    let ni = interfaces.len().max(1);
    let np = s.columns.len() / ni;
    let mut panels = vec![motion_panel(s)];
    for (i, name) in interfaces.iter().enumerate() {
        let mut lines = vec![];
        for p in 0..np {
            let k = p * ni + i;
            let probe = s.names[k].split('/').next().unwrap_or("").to_string();
            let r = rest.get(i).copied().unwrap_or(0.0);
            lines.push(Line {
                label: format!("{probe} MPS"),
                pts: finite(&s.t, s.columns[k].iter().map(|v| (v - r) * 1e3)),
                dashed: false,
                colour: p,
            });
            if let Some(lin) = s.linear.get(k) {
                lines.push(Line {
                    label: format!("{probe} modal"),
                    pts: finite(&s.t, lin.iter().map(|v| (v - r) * 1e3)),
                    dashed: true,
                    colour: p,
                });
            }
        }
        panels.push(Panel {
            title: format!(
                "{name}: elevation minus rest ({:.4} m)",
                rest.get(i).copied().unwrap_or(f64::NAN)
            ),
            unit: "mm".into(),
            lines,
        });
    }
    draw(path, &panels, 260)
}

/// loads.png: the motion, then F_x, F_z and M_y (deviation from the first sample's rest value
/// where one is given).
pub fn loads(path: &Path, s: &Series, rest: [f64; 3]) -> Result<(), Error> {
    let tl: Vec<f64> = s.loads.iter().map(|l| l[0]).collect();
    let nl = s.linear.len();
    let mut panels = vec![motion_panel(s)];
    for (q, (name, unit)) in [("F_x", "N"), ("F_z", "N"), ("M_y", "N·m")].iter().enumerate() {
        let mut lines = vec![Line {
            label: "MPS".into(),
            pts: finite(&tl, s.loads.iter().map(|l| l[q + 1] - rest[q])),
            dashed: false,
            colour: 0,
        }];
        if nl >= 3 {
            lines.push(Line {
                label: "modal".into(),
                pts: finite(&s.t, s.linear[nl - 3 + q].iter().map(|v| v - rest[q])),
                dashed: true,
                colour: 0,
            });
        }
        panels.push(Panel {
            title: format!("{name} minus rest ({:.2} {unit})", rest[q]),
            unit: unit.to_string(),
            lines,
        });
    }
    draw(path, &panels, 240)
}

/// Draws the panels stacked, sharing the time range, and tags the PNG.
fn draw(path: &Path, panels: &[Panel], height: u32) -> Result<(), Error> {
    let text = super::font_available();
    let (t0, t1) = panels
        .iter()
        .flat_map(|p| p.lines.iter().flat_map(|l| l.pts.iter().map(|x| x.0)))
        .fold((f64::MAX, f64::MIN), |(a, b), t| (a.min(t), b.max(t)));
    let (t0, t1) = if t0 < t1 { (t0, t1) } else { (0.0, 1.0) };
    {
        let root = BitMapBackend::new(path, (1000, height * panels.len() as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for v in panel.lines.iter().flat_map(|l| l.pts.iter().map(|x| x.1)) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if lo > hi {
                (lo, hi) = (-1.0, 1.0);
            }
            let pad = 0.08 * (hi - lo).max(1e-6);
            let mut b = ChartBuilder::on(area);
            b.margin(8)
                .x_label_area_size(if text { 30 } else { 4 })
                .y_label_area_size(if text { 70 } else { 4 });
            if text {
                b.caption(&panel.title, ("sans-serif", 16));
            }
            let mut chart = b.build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
            if text {
                chart
                    .configure_mesh()
                    .x_desc("t (s)")
                    .y_desc(panel.unit.as_str())
                    .draw()?;
            }
            for line in &panel.lines {
                let colour = Palette99::pick(line.colour).to_rgba();
                let style = colour.stroke_width(if line.dashed { 2 } else { 1 });
                let legend = move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 20, y)], style);
                let drawn = if line.dashed {
                    chart.draw_series(DashedLineSeries::new(line.pts.clone(), 6, 4, style))?
                } else {
                    chart.draw_series(LineSeries::new(line.pts.clone(), style))?
                };
                if text {
                    drawn.label(line.label.clone()).legend(legend);
                }
            }
            if text {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()?;
            }
        }
        root.present()?;
    }
    let titles: Vec<&str> = panels.iter().map(|p| p.title.as_str()).collect();
    tag_png(
        path,
        &[
            ("slosh:panels", &panels.len().to_string()),
            ("slosh:titles", &titles.join(" | ")),
        ],
    )?;
    Ok(())
}

/// CRC-32 (ISO-HDLC, PNG's), bitwise: the chunks here are small.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// Inserts tEXt chunks after the IHDR chunk of the PNG at `path`.
fn tag_png(path: &Path, entries: &[(&str, &str)]) -> Result<(), Error> {
    let png = std::fs::read(path)?;
    // signature (8) + IHDR (4 length + 4 type + 13 data + 4 CRC)
    if png.len() < 33 || &png[12..16] != b"IHDR" {
        return Err("not a PNG with an IHDR chunk".into());
    }
    let mut out = png[..33].to_vec();
    for (key, value) in entries {
        let mut body = b"tEXt".to_vec();
        body.extend_from_slice(key.as_bytes());
        body.push(0);
        // tEXt is Latin-1: keep ASCII, replace the rest
        body.extend(value.chars().map(|c| if c.is_ascii() { c as u8 } else { b'?' }));
        out.extend_from_slice(&((body.len() - 4) as u32).to_be_bytes());
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    }
    out.extend_from_slice(&png[33..]);
    std::fs::write(path, out)?;
    Ok(())
}

/// The tEXt entries of a PNG (key, value), for tests and tools.
pub fn png_text(path: &Path) -> std::io::Result<Vec<(String, String)>> {
    let png = std::fs::read(path)?;
    let mut out = vec![];
    let mut at = 8;
    while at + 12 <= png.len() {
        let len = u32::from_be_bytes([png[at], png[at + 1], png[at + 2], png[at + 3]]) as usize;
        let kind = &png[at + 4..at + 8];
        if at + 12 + len > png.len() {
            break;
        }
        let data = &png[at + 8..at + 8 + len];
        if kind == b"tEXt" {
            if let Some(z) = data.iter().position(|&b| b == 0) {
                out.push((
                    String::from_utf8_lossy(&data[..z]).into_owned(),
                    String::from_utf8_lossy(&data[z + 1..]).into_owned(),
                ));
            }
        }
        at += 12 + len;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_is_pngs() {
        // the CRC of the IEND chunk type, fixed in every PNG
        assert_eq!(crc32(b"IEND"), 0xae42_6082);
    }

    #[test]
    fn panels_and_titles_are_in_the_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.05).collect();
        let s = Series {
            names: vec!["left/free_surface".into(), "left/a/b".into()],
            columns: vec![
                t.iter().map(|x| 0.5 + 0.01 * x.sin()).collect(),
                t.iter().map(|x| 0.2 + 0.002 * x.cos()).collect(),
            ],
            linear: vec![
                t.iter().map(|x| 0.5 + 0.011 * x.sin()).collect(),
                t.iter().map(|x| 0.2 + 0.002 * x.cos()).collect(),
                t.iter().map(|x| x.sin()).collect(),
                t.iter().map(|_| -100.0).collect(),
                t.iter().map(|_| 50.0).collect(),
            ],
            loads: t.iter().map(|&x| [x, x.sin(), -100.0, 50.0]).collect(),
            motion: t.iter().map(|x| [0.0, 0.0, 0.01 * x.sin()]).collect(),
            t,
            ..Default::default()
        };
        let e = dir.path().join("elevations.png");
        elevations(&e, &s, &["free_surface".into(), "a/b".into()], &[0.5, 0.2]).unwrap();
        let meta = png_text(&e).unwrap();
        assert!(meta.contains(&("slosh:panels".into(), "3".into())), "{meta:?}");
        let l = dir.path().join("loads.png");
        loads(&l, &s, [0.0, -100.0, 50.0]).unwrap();
        let meta = png_text(&l).unwrap();
        assert!(meta.contains(&("slosh:panels".into(), "4".into())), "{meta:?}");
        let titles = &meta.iter().find(|m| m.0 == "slosh:titles").unwrap().1;
        assert!(titles.starts_with("tank motion | F_x minus rest"), "{titles}");
    }
}
