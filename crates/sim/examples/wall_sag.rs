//! `C_R` error against the wall's sag, for the paper's straight protocol and
//! for out and back (docs/design.md, "The wall's shape"):
//!
//! ```text
//! cargo run --release -p crosstrack-sim --example wall_sag -- docs/wall_sag.svg
//! ```
//!
//! For each sag `s` over the outbound distance `L` (the wall of radius
//! `R = L²/(8s)`, bending away from the robot) and each seed, the joint
//! identification runs with the wall check's tolerance opened (so that the
//! estimate is seen even where the wall would be flagged); prints the
//! median, 10th and 90th percentile of the error, the closed form `−b/R` of
//! the straight protocol's bias, the out-and-back protocol's flag rate at
//! the default tolerance, and writes the figure as SVG.

use std::fmt::Write as _;

use crosstrack_sim::runner::identify_only;
use crosstrack_sim::scenario::Scenario;

const SAGS_MM: [f32; 7] = [0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0];
const SEEDS: u64 = 10;

struct Point {
    sag: f32,
    median: f32,
    p10: f32,
    p90: f32,
}

fn quantile(sorted: &[f32], q: f32) -> f32 {
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    let i = ((sorted.len() - 1) as f32 * q).round() as usize;
    sorted[i]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "docs/wall_sag.svg".into());
    let mut lines: Vec<(&str, Vec<Point>)> = Vec::new();
    let mut predicted = Vec::new();
    println!(
        "| protocol | sag (mm) | R (m) | median C_R error | 10 % | 90 % | median std | flagged at default tolerance |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for protocol in ["along", "out_and_back"] {
        let mut points = Vec::new();
        for sag in SAGS_MM {
            let (mut errors, mut stds, mut flagged, mut gauge) = (Vec::new(), Vec::new(), 0, 0.0);
            let mut length = 0.0;
            for seed in 1..=SEEDS {
                let base = format!(
                    "seed = {seed}\n[identify]\nidentifier = \"joint\"\nrequired = false\nprotocol = \"{protocol}\"\n"
                );
                let s = Scenario::from_toml(&base)?;
                length = s.identify.base_mm_s * s.identify.duration_s;
                let radius = if sag > 0.0 {
                    length * length / (8.0 * sag)
                } else {
                    0.0
                };
                let wall = format!("[sonar]\nwall_radius_mm = {radius}\n");
                let truth = s.plant_config()?.c_r_at(s.identify.base_mm_s);
                let open = Scenario::from_toml(&format!(
                    "{base}wall_tolerance_c_r = 0.05\napply_unconverged = true\n{wall}"
                ))?;
                if let (_, Some(c)) = identify_only(&open)? {
                    errors.push(c.c_r() - truth);
                    stds.push(c.c_r_std.unwrap_or(f32::NAN));
                    gauge = c.gauge_mm.unwrap_or(gauge);
                }
                let (m, _) = identify_only(&Scenario::from_toml(&format!("{base}{wall}"))?)?;
                flagged += usize::from(m.wall.is_some_and(|w| w.flagged));
            }
            errors.sort_by(f32::total_cmp);
            stds.sort_by(f32::total_cmp);
            if errors.is_empty() {
                continue;
            }
            let p = Point {
                sag,
                median: quantile(&errors, 0.5),
                p10: quantile(&errors, 0.1),
                p90: quantile(&errors, 0.9),
            };
            let radius_m = if sag > 0.0 {
                length * length / (8.0 * sag) / 1000.0
            } else {
                f32::INFINITY
            };
            println!(
                "| {protocol} | {sag} | {radius_m:.0} | {:.2e} | {:.2e} | {:.2e} | {:.1e} | {flagged}/{SEEDS} |",
                p.median,
                p.p10,
                p.p90,
                quantile(&stds, 0.5)
            );
            if protocol == "along" {
                // The closed form −b/R, b the gauge the estimator found.
                predicted.push((sag, -gauge * 8.0 * sag / (length * length)));
            }
            points.push(p);
        }
        lines.push((protocol, points));
    }
    std::fs::write(&out, svg(&lines, &predicted))?;
    println!("wrote {out}");
    Ok(())
}

/// A plain SVG chart: median with a 10–90 % band per protocol, and the
/// closed form.
fn svg(lines: &[(&str, Vec<Point>)], predicted: &[(f32, f32)]) -> String {
    let (w, h, left, right, top, bottom) = (800.0_f32, 500.0_f32, 90.0, 20.0, 40.0, 60.0);
    let x_max = SAGS_MM[SAGS_MM.len() - 1];
    let mut y_min = 0.0_f32;
    let mut y_max = 0.0_f32;
    for (_, pts) in lines {
        for p in pts {
            y_min = y_min.min(p.p10);
            y_max = y_max.max(p.p90);
        }
    }
    for &(_, y) in predicted {
        y_min = y_min.min(y);
    }
    let pad = 0.05 * (y_max - y_min);
    let (y_min, y_max) = (y_min - pad, y_max + pad);
    let px = |x: f32| left + (w - left - right) * x / x_max;
    let py = |y: f32| top + (h - top - bottom) * (y_max - y) / (y_max - y_min);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">C_R error against wall sag over the 1.2 m driven ({SEEDS} seeds: median, 10-90 %)</text>"#,
        w / 2.0
    );
    // Axes and ticks.
    let (x0, x1, y0, y1) = (px(0.0), px(x_max), py(y_min), py(y_max));
    let _ = writeln!(
        s,
        r#"<path d="M{x0} {y1} L{x0} {y0} L{x1} {y0}" stroke="black" fill="none"/>"#
    );
    for sag in SAGS_MM {
        let x = px(sag);
        let _ = writeln!(
            s,
            r#"<text x="{x}" y="{}" text-anchor="middle">{sag}</text>"#,
            y0 + 18.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">sag (mm)</text>"#,
        (x0 + x1) / 2.0,
        h - 15.0
    );
    let step = nice_step((y_max - y_min) / 6.0);
    let mut y = (y_min / step).ceil() * step;
    while y <= y_max {
        let yy = py(y);
        let _ = writeln!(s, r##"<path d="M{x0} {yy} L{x1} {yy}" stroke="#ddd"/>"##);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{y:.1e}</text>"#,
            x0 - 5.0,
            yy + 4.0
        );
        y += step;
    }
    let _ = writeln!(
        s,
        r#"<text transform="translate(20 {}) rotate(-90)" text-anchor="middle">C_R identified - C_R true</text>"#,
        (y0 + y1) / 2.0
    );
    let colours = ["#d62728", "#1f77b4"];
    for ((name, pts), colour) in lines.iter().zip(colours) {
        let band: Vec<String> = pts
            .iter()
            .map(|p| format!("{} {}", px(p.sag), py(p.p90)))
            .chain(
                pts.iter()
                    .rev()
                    .map(|p| format!("{} {}", px(p.sag), py(p.p10))),
            )
            .collect();
        let _ = writeln!(
            s,
            r#"<path d="M{} Z" fill="{colour}" fill-opacity="0.15"/>"#,
            band.join(" L")
        );
        let line: Vec<String> = pts
            .iter()
            .map(|p| format!("{} {}", px(p.sag), py(p.median)))
            .collect();
        let _ = writeln!(
            s,
            r#"<path d="M{}" stroke="{colour}" stroke-width="2" fill="none"/>"#,
            line.join(" L")
        );
        let _ = name;
    }
    let closed: Vec<String> = predicted
        .iter()
        .map(|&(x, y)| format!("{} {}", px(x), py(y)))
        .collect();
    let _ = writeln!(
        s,
        r#"<path d="M{}" stroke="black" stroke-dasharray="6 4" fill="none"/>"#,
        closed.join(" L")
    );
    let legend = [
        ("along the wall (the paper's protocol)", colours[0], ""),
        ("out and back (closures)", colours[1], ""),
        (
            "closed form -b/R (along)",
            "black",
            r#" stroke-dasharray="6 4""#,
        ),
    ];
    for (i, (label, colour, dash)) in legend.iter().enumerate() {
        #[allow(clippy::cast_precision_loss)]
        let yy = y0 - 20.0 - 20.0 * i as f32;
        let xx = x0 + 20.0;
        let _ = writeln!(
            s,
            r#"<path d="M{xx} {yy} L{} {yy}" stroke="{colour}" stroke-width="2"{dash}/>"#,
            xx + 30.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}">{label}</text>"#,
            xx + 38.0,
            yy + 4.0
        );
    }
    s.push_str("</svg>\n");
    s
}

fn nice_step(raw: f32) -> f32 {
    let p = 10.0_f32.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}
