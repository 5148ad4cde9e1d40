//! Plots: PNG/SVG rendered in memory from synthetic data.
//!
//! Set `GEAROPT_PLOT_DIR=/some/dir` to also write the rendered images there for inspection.

use std::time::Instant;

use gearopt::plot::{
    map_colours, map_plot, map_png, map_svg, stability_runs, sweep_plot, sweep_png, FoldPoint,
    ImpactRegion, MapPlot, MarkedPoint, PlotError, StabilityRun, SweepPlot, SweepPoint,
    DEFAULT_SWEEP_X_LABEL, DEFAULT_SWEEP_Y_LABEL, SAFE_STATE_COLOUR,
};
use image::RgbImage;

fn dump(name: &str, bytes: &[u8]) {
    if let Some(dir) = std::env::var_os("GEAROPT_PLOT_DIR") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("create GEAROPT_PLOT_DIR");
        std::fs::write(dir.join(name), bytes).expect("write plot");
    }
}

/// Decode a PNG, checking the signature and the IHDR size first.
fn decode(png: &[u8], width: u32, height: u32) -> RgbImage {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&png[12..16], b"IHDR");
    let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
    let h = u32::from_be_bytes([png[20], png[21], png[22], png[23]]);
    assert_eq!((w, h), (width, height), "IHDR size");
    let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .expect("PNG decodes")
        .to_rgb8();
    assert_eq!(img.dimensions(), (width, height));
    img
}

/// The contents of every `<text>` element of an SVG (plotters writes one text per element).
fn svg_texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find("<text") {
        rest = &rest[start..];
        let Some(open_end) = rest.find('>') else {
            break;
        };
        let Some(close) = rest.find("</text>") else {
            break;
        };
        let body = rest[open_end + 1..close]
            .trim()
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&apos;", "'")
            .replace("&amp;", "&");
        out.push(body);
        rest = &rest[close + 7..];
    }
    out
}

fn assert_has_text(svg: &str, want: &str) {
    let texts = svg_texts(svg);
    assert!(
        texts.iter().any(|t| t == want),
        "SVG has no text element {want:?}; texts: {texts:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Frequency response
// ---------------------------------------------------------------------------------------------

/// A synthetic S-shaped response: Ω(t) = 1 + 0.1(t³ − 3t), λa = 1 + t for t ∈ [−2, 2]; folds at
/// t = ±1 (Ω = 1.2 and 0.8), unstable for |t| < 1, the fold points themselves marginal.
fn s_curve() -> SweepPlot {
    let n = 201;
    let points: Vec<SweepPoint> = (0..n)
        .map(|k| {
            let t = -2.0 + 4.0 * k as f64 / (n - 1) as f64;
            let amp = 1.0 + t;
            let mean = 0.8;
            SweepPoint {
                omega: 1.0 + 0.1 * (t * t * t - 3.0 * t),
                lambda_amp: amp,
                lambda_max: mean + amp,
                lambda_min: mean - amp,
                stable: t.abs() > 1.0 + 1e-12,
            }
        })
        .collect();
    SweepPlot {
        title: "Synthetic S-curve, b = 1".into(),
        folds: vec![
            FoldPoint {
                omega: 1.2,
                lambda_amp: 0.0,
            },
            FoldPoint {
                omega: 0.8,
                lambda_amp: 2.0,
            },
        ],
        impacts: vec![
            ImpactRegion {
                omega_lo: 0.85,
                omega_hi: 1.05,
                label: "1".into(),
            },
            ImpactRegion {
                omega_lo: 1.05,
                omega_hi: 1.15,
                label: "2".into(),
            },
        ],
        band: Some((0.95, 1.0)),
        backlash: Some(1.0),
        ..SweepPlot::new("", points)
    }
}

#[test]
fn runs_share_boundaries_and_split_at_folds() {
    let p = s_curve();
    let stable: Vec<bool> = p.points.iter().map(|q| q.stable).collect();
    let runs = stability_runs(&stable);
    // t = −1 is point 50, t = +1 point 150: the marginal fold points end the stable runs.
    assert_eq!(
        runs,
        vec![
            StabilityRun {
                start: 0,
                end: 50,
                stable: true
            },
            StabilityRun {
                start: 50,
                end: 150,
                stable: false
            },
            StabilityRun {
                start: 150,
                end: 200,
                stable: true
            },
        ]
    );
    // A marginal point inside a stable stretch does not split it; a single point is one run.
    let runs = stability_runs(&[true, true, false, true]);
    assert_eq!(
        runs,
        vec![StabilityRun {
            start: 0,
            end: 3,
            stable: true
        }]
    );
    assert_eq!(
        stability_runs(&[false]),
        vec![StabilityRun {
            start: 0,
            end: 0,
            stable: false
        }]
    );
    assert!(stability_runs(&[]).is_empty());
    // Two unstable points in a row are dashed between them.
    let runs = stability_runs(&[true, false, false, true]);
    assert_eq!(runs.len(), 3);
    for w in runs.windows(2) {
        assert_eq!(w[0].end, w[1].start, "no gap between runs");
        assert_ne!(w[0].stable, w[1].stable);
    }
    assert_eq!(
        runs[1],
        StabilityRun {
            start: 1,
            end: 2,
            stable: false
        }
    );
}

#[test]
fn folding_sweep_renders_with_legend() {
    let p = s_curve();
    let (png, svg) = sweep_plot(&p, 1000, 700).expect("sweep renders");
    dump("sweep.png", &png);
    dump("sweep.svg", svg.as_bytes());
    let img = decode(&png, 1000, 700);

    for label in [
        "Synthetic S-curve, b = 1",
        DEFAULT_SWEEP_X_LABEL,
        DEFAULT_SWEEP_Y_LABEL,
        "λ amplitude",
        "λmax, λmin",
        "stable",
        "unstable",
        "fold",
        "±b",
        "impact I = 1",
        "impact I = 2",
        "operating band",
    ] {
        assert_has_text(&svg, label);
    }

    // The unstable middle part is dashed: many more separate λ-amplitude paths than runs.
    let amp_paths = svg.matches("stroke=\"#1F59A0\"").count();
    assert!(
        amp_paths > 20,
        "expected dashes of the λ-amplitude curve, found {amp_paths} paths"
    );

    // The PNG shows the λ-amplitude curve, the red fold markers and dark text in the title band.
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count([31, 89, 160]) > 500, "λ-amplitude curve drawn");
    assert!(count([200, 20, 30]) > 20, "fold markers drawn");
    let dark_in_title = (0..1000)
        .flat_map(|x| (0..35).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&v| v < 100))
        .count();
    assert!(
        dark_in_title > 100,
        "title text rendered with the embedded font"
    );
}

#[test]
fn sweep_without_annotations_omits_their_legend_entries() {
    let mut p = s_curve();
    p.folds.clear();
    p.impacts.clear();
    p.band = None;
    p.backlash = None;
    for q in &mut p.points {
        q.stable = true;
    }
    let svg = gearopt::plot::sweep_svg(&p, 800, 600).expect("renders");
    let texts = svg_texts(&svg);
    assert!(texts.iter().any(|t| t == "stable"));
    for absent in ["unstable", "fold", "±b", "operating band", "impact I = 1"] {
        assert!(!texts.iter().any(|t| t == absent), "{absent} in legend");
    }
    // A single point still renders.
    let one = SweepPlot::new("one point", vec![p.points[0]]);
    let png = sweep_png(&one, 400, 300).expect("single point renders");
    decode(&png, 400, 300);
}

#[test]
fn sweep_rejects_bad_input() {
    let good = s_curve();

    let mut p = good.clone();
    p.points[17].lambda_amp = f64::NAN;
    match sweep_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "points[17].lambda_amp"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.points[3].omega = f64::INFINITY;
    assert!(matches!(
        sweep_plot(&p, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    let mut p = good.clone();
    p.folds[1].omega = f64::NEG_INFINITY;
    assert!(matches!(
        sweep_plot(&p, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    let p = SweepPlot::new("empty", Vec::new());
    assert!(matches!(
        sweep_plot(&p, 800, 600),
        Err(PlotError::Empty { .. })
    ));

    let mut p = good.clone();
    p.band = Some((1.1, 0.9));
    assert!(matches!(
        sweep_plot(&p, 800, 600),
        Err(PlotError::Invalid { .. })
    ));

    let mut p = good.clone();
    p.impacts[0].omega_hi = f64::NAN;
    assert!(matches!(
        sweep_plot(&p, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    let mut p = good.clone();
    p.backlash = Some(-1.0);
    assert!(matches!(
        sweep_plot(&p, 800, 600),
        Err(PlotError::Invalid { .. })
    ));

    assert!(matches!(
        sweep_plot(&good, 10, 600),
        Err(PlotError::Size { .. })
    ));
    assert!(matches!(
        sweep_plot(&good, 800, 100_000),
        Err(PlotError::Size { .. })
    ));
    // Huge but finite values whose range overflows are an error, not a panic.
    let mut p = good;
    p.points[0].lambda_max = f64::MAX;
    p.points[1].lambda_min = -f64::MAX;
    assert!(sweep_plot(&p, 800, 600).is_err());
}

// ---------------------------------------------------------------------------------------------
// Parameter-plane maps
// ---------------------------------------------------------------------------------------------

fn grid(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// A map whose label is `f(x, y)` on an nx × ny grid over [0, 1]².
fn map_of(nx: usize, ny: usize, f: impl Fn(f64, f64) -> &'static str) -> MapPlot {
    let x = grid(nx, 0.0, 1.0);
    let y = grid(ny, 0.0, 1.0);
    let mut labels = Vec::with_capacity(nx * ny);
    for &yy in &y {
        for &xx in &x {
            labels.push(f(xx, yy).to_string());
        }
    }
    MapPlot::new("Map, fe = 0.2, b = 1", "Ω", "fpm", x, y, labels)
}

fn colour_of(labels: &[String], label: &str) -> [u8; 3] {
    map_colours(labels)
        .into_iter()
        .find(|(l, _)| l == label)
        .map(|(_, c)| c)
        .expect("label has a colour")
}

/// Pixel positions along a line whose colour is one of `colours`.
fn extent(pixels: impl Iterator<Item = (u32, [u8; 3])>, colours: &[[u8; 3]]) -> (u32, u32) {
    let hits: Vec<u32> = pixels
        .filter(|(_, c)| colours.contains(c))
        .map(|(k, _)| k)
        .collect();
    assert!(!hits.is_empty(), "no map cells found along the scan line");
    (hits[0], hits[hits.len() - 1])
}

#[test]
fn map_halves_have_their_colours() {
    let (w, h) = (900, 600);
    // Left half safe, right half double-sided impacts; x = i/39 puts the cell edge at x = 0.5.
    let m = map_of(40, 30, |x, _| if x < 0.5 { "1/0" } else { "2/0-1" });
    let other = colour_of(&m.labels, "2/0-1");
    assert_ne!(other, SAFE_STATE_COLOUR);
    let (png, svg) = map_plot(&m, w, h).expect("map renders");
    dump("map_halves.png", &png);
    let img = decode(&png, w, h);

    let y = h / 2;
    let row = (0..w).map(|x| (x, img.get_pixel(x, y).0));
    let (left, right) = extent(row, &[SAFE_STATE_COLOUR, other]);
    assert!(right - left > w / 3, "plot area spans the width");
    let mid = (left + right) / 2;
    let quarter = (right - left) / 4;
    assert_eq!(img.get_pixel(left + quarter, y).0, SAFE_STATE_COLOUR);
    assert_eq!(img.get_pixel(right - quarter, y).0, other);
    // The colour changes at the middle of the plot area (the x = 0.5 cell edge), ±1 %.
    let tol = (right - left) / 100 + 1;
    assert_eq!(img.get_pixel(mid - tol, y).0, SAFE_STATE_COLOUR);
    assert_eq!(img.get_pixel(mid + tol, y).0, other);

    for text in ["Map, fe = 0.2, b = 1", "Ω", "fpm", "1/0", "2/0-1"] {
        assert_has_text(&svg, text);
    }
}

#[test]
fn map_rows_run_bottom_to_top() {
    let (w, h) = (700, 700);
    let m = map_of(20, 41, |_, y| if y < 0.5 { "1/0" } else { "1/1" });
    let other = colour_of(&m.labels, "1/1");
    let img = decode(&map_png(&m, w, h).expect("renders"), w, h);
    let row = (0..w).map(|x| (x, img.get_pixel(x, h / 2).0));
    let (l, r) = extent(row, &[SAFE_STATE_COLOUR, other]);
    let xm = (l + r) / 2;
    let col = (0..h).map(|y| (y, img.get_pixel(xm, y).0));
    let (top, bottom) = extent(col, &[SAFE_STATE_COLOUR, other]);
    let q = (bottom - top) / 4;
    // Pixel rows grow downwards: the y[0] row (safe) is at the bottom.
    assert_eq!(img.get_pixel(xm, bottom - q).0, SAFE_STATE_COLOUR);
    assert_eq!(img.get_pixel(xm, top + q).0, other);
}

/// A 501 × 801 map with curved region boundaries (every row differs from its neighbours).
fn big_map() -> MapPlot {
    let x = grid(501, 0.05, 2.0);
    let y = grid(801, 0.0, 2.0);
    let mut labels = Vec::with_capacity(501 * 801);
    for &yy in &y {
        for &xx in &x {
            let l = if yy > 1.2 + 0.4 * (3.0 * xx).sin() {
                "2/0-1"
            } else if (xx - 1.0).powi(2) + (yy - 0.5).powi(2) < 0.1 {
                "1/1"
            } else if xx > 1.6 && yy < 0.8 {
                "0/-"
            } else if xx < 0.3 {
                "1/2"
            } else {
                "1/0"
            };
            labels.push(l.to_string());
        }
    }
    let mut m = MapPlot::new(
        "Large map, fe = 0.2, ξ = 0.05",
        "Ω (mesh frequency / natural frequency)",
        "fpm (static load)",
        x,
        y,
        labels,
    );
    m.band = Some((0.9, 1.1));
    m.marked = Some(MarkedPoint {
        x: 1.0,
        y: 0.5,
        text: "design".into(),
    });
    m.boundary = (0..400)
        .map(|k| {
            let xx = 0.05 + 1.95 * k as f64 / 399.0;
            (xx, 1.2 + 0.4 * (3.0 * xx).sin())
        })
        .collect();
    m
}

#[test]
fn large_map_is_fast_and_its_svg_small() {
    let m = big_map();
    let t = Instant::now();
    let png = map_png(&m, 1200, 900).expect("PNG renders");
    let t_png = t.elapsed();
    let t = Instant::now();
    let svg = map_svg(&m, 1200, 900).expect("SVG renders");
    let t_svg = t.elapsed();
    println!(
        "501×801 map: PNG {:.1} ms ({} kB), SVG {:.1} ms ({} kB, {} rects)",
        t_png.as_secs_f64() * 1e3,
        png.len() / 1024,
        t_svg.as_secs_f64() * 1e3,
        svg.len() / 1024,
        svg.matches("<rect").count()
    );
    dump("map_large.png", &png);
    dump("map_large.svg", svg.as_bytes());
    decode(&png, 1200, 900);
    assert!(svg.len() < 3_000_000, "SVG is {} bytes", svg.len());
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("shape-rendering: crispEdges"));
    // Without merging there would be 401 301 cells.
    assert!(svg.matches("<rect").count() < 10_000);
    // Generous bound (the measured time is far below): catches accidental per-cell work.
    assert!(t_png.as_secs_f64() < 5.0, "PNG took {t_png:?}");
    for text in [
        "Large map, fe = 0.2, ξ = 0.05",
        "Ω (mesh frequency / natural frequency)",
        "fpm (static load)",
        "state",
        "0/-",
        "1/0",
        "1/1",
        "1/2",
        "2/0-1",
        "operating band",
        "design",
        "boundary",
    ] {
        assert_has_text(&svg, text);
    }
}

#[test]
fn map_colours_are_fixed_and_distinct() {
    let labels: Vec<String> = ["2/0-1", "1/1", "1/0", "0/-", "1/2", "2/1-2", "1/F"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let c = map_colours(&labels);
    let names: Vec<&str> = c.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(names, ["0/-", "1/0", "1/1", "1/2", "1/F", "2/0-1", "2/1-2"]);
    assert_eq!(c[1].1, SAFE_STATE_COLOUR);
    for i in 0..c.len() {
        for j in 0..i {
            assert_ne!(c[i].1, c[j].1, "{} and {} share a colour", c[i].0, c[j].0);
        }
    }
    // Order of appearance does not matter.
    let mut rev = labels.clone();
    rev.reverse();
    assert_eq!(map_colours(&rev), c);
    // Many labels still get distinct colours.
    let many: Vec<String> = (0..40).map(|k| format!("{k}/x")).collect();
    let c = map_colours(&many);
    for i in 0..c.len() {
        for j in 0..i {
            assert_ne!(c[i].1, c[j].1);
        }
    }
}

#[test]
fn map_rendering_is_deterministic() {
    let m = map_of(30, 20, |x, y| if x + y < 1.0 { "1/0" } else { "1/1" });
    let a = map_plot(&m, 600, 400).expect("renders");
    let b = map_plot(&m, 600, 400).expect("renders");
    assert_eq!(a, b);
}

#[test]
fn map_rejects_bad_input() {
    let good = map_of(10, 8, |x, _| if x < 0.5 { "1/0" } else { "1/1" });

    let mut m = good.clone();
    m.labels.pop();
    match map_plot(&m, 800, 600) {
        Err(PlotError::Length { len, expected, .. }) => assert_eq!((len, expected), (79, 80)),
        other => panic!("expected Length, got {other:?}"),
    }

    let mut m = good.clone();
    m.x[4] = f64::NAN;
    match map_plot(&m, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "x[4]"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut m = good.clone();
    m.y[7] = f64::INFINITY;
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    let mut m = good.clone();
    m.y.swap(2, 3);
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::NotIncreasing { index: 3, .. })
    ));

    let mut m = good.clone();
    m.x.clear();
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::Empty { .. })
    ));

    let mut m = good.clone();
    m.labels[5] = String::new();
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::Invalid { .. })
    ));

    let mut m = good.clone();
    m.band = Some((f64::NAN, 1.0));
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    let mut m = good.clone();
    m.boundary.push((0.5, f64::NAN));
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    let mut m = good.clone();
    m.marked = Some(MarkedPoint {
        x: f64::INFINITY,
        y: 0.0,
        text: "x".into(),
    });
    assert!(matches!(
        map_plot(&m, 800, 600),
        Err(PlotError::NonFinite { .. })
    ));

    assert!(matches!(map_plot(&good, 0, 0), Err(PlotError::Size { .. })));

    // A 1 × 1 grid is valid.
    let one = MapPlot::new("", "x", "y", vec![1.0], vec![2.0], vec!["1/0".to_string()]);
    decode(
        &map_png(&one, 300, 300).expect("1 × 1 map renders"),
        300,
        300,
    );
}

#[test]
fn smallest_images_render() {
    // The smallest accepted size with a long title and a crowded legend still renders.
    let mut p = s_curve();
    p.title = "A very long title that is much wider than the image itself, b = 1".into();
    let (png, _) = sweep_plot(&p, 200, 200).expect("small sweep renders");
    dump("sweep_small.png", &png);
    decode(&png, 200, 200);
    // 30 distinct labels in vertical stripes: more than the legend can list at this size.
    let x = grid(60, 0.0, 1.0);
    let y = grid(50, 0.0, 1.0);
    let labels = (0..50 * 60)
        .map(|k| format!("{}/{}", (k % 60) / 2, k % 2))
        .collect();
    let m = MapPlot::new("crowded", "x", "y", x, y, labels);
    let (png, svg) = map_plot(&m, 200, 200).expect("small map renders");
    dump("map_small.png", &png);
    decode(&png, 200, 200);
    assert!(
        svg_texts(&svg).iter().any(|t| t.ends_with(" more")),
        "overflowing legend entries are summarised"
    );
}
