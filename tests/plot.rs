//! Plots: PNG/SVG rendered in memory from synthetic data.
//!
//! Set `GEAROPT_PLOT_DIR=/some/dir` to also write the rendered images there for inspection.

use std::time::Instant;

use gearopt::plot::{
    map_colours, map_plot, map_png, map_svg, stability_runs, sweep_plot, sweep_png, FoldPoint,
    GridLabels, ImpactRegion, MapPlot, MarkedPoint, PlotError, StabilityRun, SweepPlot, SweepPoint,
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

fn colour_of<'a, S: AsRef<str> + ?Sized + 'a>(
    labels: impl IntoIterator<Item = &'a S>,
    label: &str,
) -> [u8; 3] {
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
    // A label keeps its colour whatever other labels share the picture (a map and a chart
    // of one report): each label alone, and with the others in two different subsets.
    let colour = |set: &[&str], label: &str| {
        map_colours(set)
            .into_iter()
            .find(|(l, _)| l == label)
            .map(|(_, c)| c)
    };
    for label in [
        "1/1",
        "2/0-1",
        "1/2",
        "2/1-2",
        "1/F",
        "1/0, margin",
        "3/0-1-2",
        "4/1",
    ] {
        let alone = colour(&[label], label);
        assert_eq!(colour(&[label, "2/0-2", "0/-"], label), alone, "{label}");
        assert_eq!(colour(&["2/1", label, "1/0"], label), alone, "{label}");
    }
    assert_ne!(colour(&["1/1"], "1/1"), colour(&["2/0-1"], "2/0-1"));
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
fn grid_labels_keep_every_point_and_each_label_once() {
    let input = ["1/0", "1/0", "2/0-1", "1/0", "?", "2/0-1", "?", "?"];
    let g: GridLabels = input.iter().collect::<Vec<_>>().into_iter().collect();
    assert_eq!(g.len(), input.len());
    assert!(g.iter().eq(input.iter().copied()));
    assert_eq!(g.names(), ["1/0", "2/0-1", "?"]);
    assert_eq!(g.ids(), [0, 0, 1, 0, 2, 1, 2, 2]);
    assert_eq!(g.get(4), Some("?"));
    assert_eq!(g.get(8), None);
    // Equal by the points' labels, not by how they are stored.
    let mut h: GridLabels = ["?", "2/0-1", "1/0", "9/9"].iter().collect();
    for (i, l) in input.iter().enumerate().take(4) {
        assert!(h.set(i, l));
    }
    for l in &input[4..] {
        h.push(l);
    }
    assert_ne!(h.names(), g.names());
    assert_eq!(h, g);
    assert_eq!(format!("{h:?}"), format!("{input:?}"));
    assert!(h.set(7, "1/0"));
    assert_ne!(h, g);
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

    // A blank label is named by its first point in grid order.
    let mut m = good.clone();
    assert!(m.labels.set(5, ""));
    assert!(m.labels.set(3, " "));
    assert!(m.labels.set(2, ""));
    match map_plot(&m, 800, 600) {
        Err(PlotError::Invalid { what, .. }) => assert_eq!(what, "labels[2]"),
        other => panic!("expected Invalid, got {other:?}"),
    }
    // A replaced label no point uses any more is not checked, nor in the legend.
    let mut m = good.clone();
    assert!(m.labels.set(79, ""));
    assert!(m.labels.set(78, "9/9"));
    assert!(m.labels.set(79, "1/1"));
    assert!(m.labels.set(78, "1/1"));
    let (_, svg) = map_plot(&m, 800, 600).expect("the unused labels are ignored");
    assert!(svg.contains("1/1") && !svg.contains("9/9"));
    assert!(!m.labels.set(80, "1/0"));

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
    let labels: Vec<String> = (0..50 * 60)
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

// ---------------------------------------------------------------------------------------------
// Overlays, rectangles, heatmaps and scatter plots
// ---------------------------------------------------------------------------------------------

use gearopt::plot::{
    heatmap_colour, heatmap_plot, scatter_plot, HeatmapPlot, Overlay, Rect, ScatterPlot,
    ScatterPoint, DESIGN_COLOUR, FRONT_COLOUR, MISSING_COLOUR, OVERLAY_COLOURS, RECT_COLOURS,
    SAFE_LABEL,
};

/// Every SVG text that is a number (tick labels).
fn numbers(svg: &str) -> Vec<f64> {
    svg_texts(svg)
        .iter()
        .filter_map(|t| t.parse::<f64>().ok())
        .collect()
}

/// `#RRGGBB` as plotters writes it in SVG attributes.
fn hex(c: [u8; 3]) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

fn count_colour(img: &RgbImage, c: [u8; 3]) -> usize {
    img.pixels().filter(|p| p.0 == c).count()
}

/// Whether a pixel within `r` of `(x, y)` has colour `c`.
fn near(img: &RgbImage, (x, y): (u32, u32), r: u32, c: [u8; 3]) -> bool {
    (x.saturating_sub(r)..=x + r)
        .flat_map(|xx| (y.saturating_sub(r)..=y + r).map(move |yy| (xx, yy)))
        .any(|(xx, yy)| img.get_pixel(xx, yy).0 == c)
}

/// A dashed overlay reaching beyond the branch: Ω ∈ [0.7, 1.5], λ amplitude up to 10.
fn overlay(label: &str, n: usize) -> Overlay {
    let points = (0..n)
        .map(|k| {
            let omega = 0.7 + 0.8 * k as f64 / (n - 1).max(1) as f64;
            let amp = 10.0 / (1.0 + 30.0 * (omega - 1.0).powi(2));
            SweepPoint {
                omega,
                lambda_amp: amp,
                lambda_max: f64::NAN, // not drawn, not checked
                lambda_min: f64::NAN,
                stable: true,
            }
        })
        .collect();
    Overlay {
        label: label.into(),
        points,
    }
}

#[test]
fn sweep_overlays_are_dashed_muted_and_widen_the_axes() {
    let plain = s_curve();
    let mut p = plain.clone();
    p.overlays = vec![
        overlay("first-order (search form), dashed", 120),
        overlay("linear", 1),
    ];
    let (png, svg) = sweep_plot(&p, 1000, 700).expect("sweep with overlays renders");
    dump("sweep_overlays.png", &png);
    dump("sweep_overlays.svg", svg.as_bytes());
    let img = decode(&png, 1000, 700);
    let (_, plain_svg) = sweep_plot(&plain, 1000, 700).expect("renders");
    let plain_img = decode(&sweep_png(&plain, 1000, 700).expect("renders"), 1000, 700);

    assert_has_text(&svg, "first-order (search form), dashed");
    assert_has_text(&svg, "linear");
    assert_has_text(&svg, "λ amplitude");
    // Dashed: many separate paths in the first overlay colour (the plain plot has none).
    let stroke = format!("stroke=\"{}\"", hex(OVERLAY_COLOURS[0]));
    assert!(svg.matches(&stroke).count() > 20, "overlay dashes");
    assert_eq!(plain_svg.matches(&stroke).count(), 0);
    assert_ne!(OVERLAY_COLOURS[0], OVERLAY_COLOURS[1]);
    // Drawn in the PNG, without hiding the main curve.
    assert!(
        count_colour(&img, OVERLAY_COLOURS[0]) > 150,
        "overlay drawn"
    );
    assert_eq!(count_colour(&plain_img, OVERLAY_COLOURS[0]), 0);
    assert!(
        count_colour(&img, [31, 89, 160]) > 500,
        "λ-amplitude curve drawn"
    );
    // The overlay's λ amplitude of 10 widens the λ axis (the branch alone stays below 4).
    let max = |s: &str| numbers(s).into_iter().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        max(&svg) >= 8.0,
        "λ axis reaches the overlay: {}",
        max(&svg)
    );
    assert!(max(&plain_svg) < 5.0, "plain λ axis: {}", max(&plain_svg));
}

#[test]
fn sweep_rejects_bad_overlays() {
    let mut good = s_curve();
    good.overlays = vec![overlay("first", 20), overlay("second", 5)];
    sweep_plot(&good, 800, 600).expect("good overlays render");

    let mut p = good.clone();
    p.overlays[0].points[5].lambda_amp = f64::NAN;
    match sweep_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => {
            assert_eq!(what, "overlays[0].points[5].lambda_amp")
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.overlays[1].points[0].omega = f64::INFINITY;
    match sweep_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "overlays[1].points[0].omega"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.overlays[1].points.clear();
    match sweep_plot(&p, 800, 600) {
        Err(PlotError::Empty { what }) => assert_eq!(what, "overlays[1].points"),
        other => panic!("expected Empty, got {other:?}"),
    }

    let mut p = good.clone();
    p.overlays[0].label = "  ".into();
    match sweep_plot(&p, 800, 600) {
        Err(PlotError::Invalid { what, .. }) => assert_eq!(what, "overlays[0].label"),
        other => panic!("expected Invalid, got {other:?}"),
    }

    let mut p = good;
    p.overlays[0].points[0].lambda_amp = f64::MAX;
    p.overlays[0].points[1].lambda_amp = -f64::MAX;
    assert!(sweep_plot(&p, 800, 600).is_err());
}

/// Pixel row of the data value `v` in a plot spanning `[lo, hi]` over rows `top..=bottom`.
fn row_of(v: f64, (lo, hi): (f64, f64), (top, bottom): (u32, u32)) -> u32 {
    (f64::from(bottom) - (v - lo) / (hi - lo) * f64::from(bottom - top)).round() as u32
}

#[test]
fn map_rects_are_outlined_clipped_and_listed() {
    let (w, h) = (900, 600);
    let mut m = map_of(40, 30, |x, _| if x < 0.5 { "1/0" } else { "2/0-1" });
    m.rects = vec![
        Rect {
            x: (-5.0, 5.0),
            y: (0.3, 0.6),
            label: "robust safe b, all Ω".into(),
        },
        Rect {
            x: (0.6, 0.8),
            y: (0.1, 0.2),
            label: "tolerance box".into(),
        },
    ];
    let other = colour_of(&m.labels, "2/0-1");
    let (png, svg) = map_plot(&m, w, h).expect("map with rects renders");
    dump("map_rects.png", &png);
    let img = decode(&png, w, h);
    let cells = [SAFE_STATE_COLOUR, other];
    let (left, right) = extent((0..w).map(|x| (x, img.get_pixel(x, h / 2).0)), &cells);
    let xq = left + (right - left) / 4;
    let (top, bottom) = extent((0..h).map(|y| (y, img.get_pixel(xq, y).0)), &cells);
    // The y cells span [−1/58, 1 + 1/58].
    let yr = (-1.0 / 58.0, 1.0 + 1.0 / 58.0);
    let magenta = RECT_COLOURS[0];
    for v in [0.3, 0.6] {
        let y = row_of(v, yr, (top, bottom));
        assert!(near(&img, (xq, y), 2, magenta), "edge y = {v} at row {y}");
        // The edge runs across the whole plot area and stops at its sides (clipped).
        let edge = (y.saturating_sub(2)..=y + 2)
            .find(|&yy| img.get_pixel(xq, yy).0 == magenta)
            .expect("edge row");
        assert_eq!(img.get_pixel(left + 2, edge).0, magenta);
        assert_eq!(img.get_pixel(right - 2, edge).0, magenta);
        for x in (0..left.saturating_sub(3)).chain(right + 3..right + 8) {
            assert_ne!(
                img.get_pixel(x, edge).0,
                magenta,
                "drawn outside at x = {x}"
            );
        }
    }
    // Not filled: the cells show inside.
    let mid = row_of(0.45, yr, (top, bottom));
    assert_eq!(img.get_pixel(xq, mid).0, SAFE_STATE_COLOUR);
    assert_eq!(img.get_pixel(right - (right - left) / 4, mid).0, other);
    // The tolerance box in the second colour.
    assert_ne!(RECT_COLOURS[0], RECT_COLOURS[1]);
    assert!(
        count_colour(&img, RECT_COLOURS[1]) > 100,
        "tolerance box drawn"
    );

    assert_has_text(&svg, "robust safe b, all Ω");
    assert_has_text(&svg, "tolerance box");
    assert!(svg.contains(&format!("stroke=\"{}\"", hex(magenta))));
}

#[test]
fn map_rejects_bad_rects() {
    let mut good = map_of(10, 8, |x, _| if x < 0.5 { "1/0" } else { "1/1" });
    good.rects = vec![Rect {
        x: (0.2, 0.4),
        y: (0.1, 0.9),
        label: "box".into(),
    }];
    map_plot(&good, 600, 400).expect("good rect renders");

    let mut m = good.clone();
    m.rects[0].x.1 = f64::NAN;
    match map_plot(&m, 600, 400) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "rects[0].x.hi"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut m = good.clone();
    m.rects[0].y = (0.9, 0.1);
    match map_plot(&m, 600, 400) {
        Err(PlotError::Invalid { what, .. }) => assert_eq!(what, "rects[0].y"),
        other => panic!("expected Invalid, got {other:?}"),
    }

    let mut m = good.clone();
    m.rects[0].label.clear();
    match map_plot(&m, 600, 400) {
        Err(PlotError::Invalid { what, .. }) => assert_eq!(what, "rects[0].label"),
        other => panic!("expected Invalid, got {other:?}"),
    }

    // A rectangle entirely outside the grid is drawn as nothing.
    let mut m = good;
    m.rects[0].x = (7.0, 9.0);
    map_plot(&m, 600, 400).expect("outside rect renders");
}

#[test]
fn safe_label_has_the_safe_colour() {
    assert_eq!(SAFE_LABEL, "safe");
    let labels: Vec<String> = ["unsafe", "safe", "1/0", "1/1"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(colour_of(&labels, "safe"), SAFE_STATE_COLOUR);
    assert_eq!(colour_of(&labels, "1/0"), SAFE_STATE_COLOUR);
    assert_ne!(colour_of(&labels, "unsafe"), SAFE_STATE_COLOUR);
    assert_ne!(colour_of(&labels, "unsafe"), colour_of(&labels, "1/1"));
}

/// Whether a pixel is part of a colormap cell (clearly saturated, unlike text, axes or grey).
fn saturated(c: [u8; 3]) -> bool {
    let (lo, hi) = (c.iter().min().unwrap(), c.iter().max().unwrap());
    hi - lo > 30
}

/// The longest run of saturated pixels along a scan line.
fn cell_run(pixels: impl Iterator<Item = (u32, [u8; 3])>) -> (u32, u32) {
    let mut best = (0, 0);
    let mut start: Option<u32> = None;
    let mut last = 0;
    for (k, c) in pixels {
        match (saturated(c), start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                if k - 1 - s > best.1 - best.0 {
                    best = (s, k - 1);
                }
                start = None;
            }
            _ => {}
        }
        last = k;
    }
    if let Some(s) = start {
        if last - s > best.1 - best.0 {
            best = (s, last);
        }
    }
    assert!(best.1 > best.0, "no cells along the scan line");
    best
}

/// A 6 × 5 heatmap with values i + 6 j, one missing point at (2, 3) and a marked point.
fn heat() -> HeatmapPlot {
    let (nx, ny) = (6, 5);
    let mut values: Vec<Option<f64>> = (0..nx * ny).map(|k| Some(k as f64)).collect();
    values[3 * nx + 2] = None;
    HeatmapPlot {
        title: "Heatmap, fe = 0.2".into(),
        x_label: "Ω".into(),
        y_label: "fpm".into(),
        x: grid(nx, 0.0, 1.0),
        y: grid(ny, 0.0, 1.0),
        values,
        value_label: "max λ amplitude".into(),
        marked: vec![MarkedPoint {
            x: 0.2,
            y: 0.25,
            text: "design".into(),
        }],
    }
}

/// Plot-area pixel extents `(left, right, top, bottom)` of a heatmap, from its cells.
fn heat_extent(img: &RgbImage) -> (u32, u32, u32, u32) {
    let (w, h) = img.dimensions();
    let (left, right) = cell_run((0..w).map(|x| (x, img.get_pixel(x, h / 2).0)));
    let xc = left + (right - left) * 3 / 4;
    let (top, bottom) = cell_run((0..h).map(|y| (y, img.get_pixel(xc, y).0)));
    (left, right, top, bottom)
}

#[test]
fn heatmap_cells_span_the_colormap() {
    let (w, h) = (900, 600);
    let p = heat();
    let (png, svg) = heatmap_plot(&p, w, h).expect("heatmap renders");
    dump("heatmap.png", &png);
    dump("heatmap.svg", svg.as_bytes());
    let img = decode(&png, w, h);
    let (left, right, top, bottom) = heat_extent(&img);
    assert!(
        right - left > w / 3 && bottom - top > h / 3,
        "plot area found"
    );
    // Centre pixel of cell (i, j).
    let centre = |i: u32, j: u32| {
        (
            left + (2 * i + 1) * (right - left) / 12,
            bottom - (2 * j + 1) * (bottom - top) / 10,
        )
    };
    assert_eq!(heatmap_colour(0.0), [68, 1, 84]);
    assert_eq!(heatmap_colour(1.0), [254, 232, 37]);
    // Lowest value bottom left, highest top right, at the colormap's ends.
    assert_eq!(img.get_pixel(left + 3, bottom - 3).0, heatmap_colour(0.0));
    assert_eq!(img.get_pixel(right - 3, top + 3).0, heatmap_colour(1.0));
    let (x, y) = centre(4, 1);
    assert_eq!(img.get_pixel(x, y).0, heatmap_colour(10.0 / 29.0));
    // The missing point is grey.
    let (x, y) = centre(2, 3);
    assert_eq!(img.get_pixel(x, y).0, MISSING_COLOUR);

    for text in [
        "Heatmap, fe = 0.2",
        "Ω",
        "fpm",
        "max λ amplitude",
        "n/a",
        "design",
    ] {
        assert_has_text(&svg, text);
    }
    // Colour-bar ticks at round values of the range 0..29.
    for tick in ["0", "10", "20"] {
        assert_has_text(&svg, tick);
    }
    assert!(svg.contains("shape-rendering: crispEdges"));
}

#[test]
fn heatmap_constant_single_and_missing_grids_render() {
    let (w, h) = (700, 500);
    // Constant values take the middle colour; the colour bar is still numbered.
    let p = HeatmapPlot {
        x: grid(4, 1.0, 2.0),
        y: grid(3, 0.0, 0.5),
        values: vec![Some(3.0); 12],
        value_label: "constant".into(),
        ..heat()
    };
    let (png, svg) = heatmap_plot(&p, w, h).expect("constant heatmap renders");
    let img = decode(&png, w, h);
    let (left, right, top, bottom) = heat_extent(&img);
    let c = img
        .get_pixel((left + right) / 2 + 5, (top + bottom) / 2 + 5)
        .0;
    let mid = heatmap_colour(0.5);
    assert!(
        c.iter().zip(mid).all(|(&a, b)| a.abs_diff(b) <= 1),
        "constant colour {c:?}, middle {mid:?}"
    );
    assert!(numbers(&svg).iter().any(|v| (2.7..=3.3).contains(v)));

    // A single x value, a single y value, a single point.
    for (x, y) in [
        (vec![1.0], grid(5, 0.0, 1.0)),
        (grid(5, 0.0, 1.0), vec![0.0]),
        (vec![2.0], vec![3.0]),
    ] {
        let n = x.len() * y.len();
        let p = HeatmapPlot {
            x,
            y,
            values: (0..n).map(|k| Some(k as f64)).collect(),
            marked: Vec::new(),
            ..heat()
        };
        let (png, _) = heatmap_plot(&p, w, h).expect("single-row heatmap renders");
        let img = decode(&png, w, h);
        let (left, right, top, bottom) = heat_extent(&img);
        assert!(
            right - left > w / 3 && bottom - top > h / 3,
            "one cell fills the plot"
        );
    }

    // Every value missing: grey cells, no colour bar, still a plot.
    let p = HeatmapPlot {
        values: vec![None; 30],
        ..heat()
    };
    let (png, svg) = heatmap_plot(&p, w, h).expect("all-missing heatmap renders");
    let img = decode(&png, w, h);
    assert!(count_colour(&img, MISSING_COLOUR) > 10_000);
    assert_has_text(&svg, "n/a");
}

#[test]
fn heatmap_rejects_bad_input() {
    let good = heat();

    let mut p = good.clone();
    p.values.pop();
    match heatmap_plot(&p, 800, 600) {
        Err(PlotError::Length { len, expected, .. }) => assert_eq!((len, expected), (29, 30)),
        other => panic!("expected Length, got {other:?}"),
    }

    let mut p = good.clone();
    p.x[1] = f64::NAN;
    match heatmap_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "x[1]"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.y[3] = p.y[2];
    match heatmap_plot(&p, 800, 600) {
        Err(PlotError::NotIncreasing { what, index, .. }) => {
            assert_eq!((what.as_str(), index), ("y", 3))
        }
        other => panic!("expected NotIncreasing, got {other:?}"),
    }

    let mut p = good.clone();
    p.values[4] = Some(f64::INFINITY);
    match heatmap_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "values[4]"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.y.clear();
    p.values.clear();
    match heatmap_plot(&p, 800, 600) {
        Err(PlotError::Empty { what }) => assert_eq!(what, "y"),
        other => panic!("expected Empty, got {other:?}"),
    }

    let mut p = good.clone();
    p.marked[0].y = f64::NAN;
    match heatmap_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "marked[0].y"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    assert!(matches!(
        heatmap_plot(&good, 199, 600),
        Err(PlotError::Size { .. })
    ));

    // A finite value range too wide for the colour scale is an error, not a panic.
    let mut p = good;
    p.values[0] = Some(-f64::MAX);
    p.values[1] = Some(f64::MAX);
    assert!(heatmap_plot(&p, 800, 600).is_err());
}

/// Designs at the corners (0, 0), (10, 0), (0, 5), (10, 5), one inside at (7, 4), and three
/// highlighted ones out of x order.
fn designs() -> ScatterPlot {
    let point = |x: f64, y: f64, label: &str, highlighted: bool| ScatterPoint {
        x,
        y,
        label: label.into(),
        highlighted,
    };
    ScatterPlot {
        title: "Designs".into(),
        x_label: "mass".into(),
        y_label: "max λ amplitude".into(),
        points: vec![
            point(0.0, 0.0, "corner", false),
            point(10.0, 0.0, "corner", false),
            point(8.0, 1.0, "c03", true),
            point(0.0, 5.0, "corner", false),
            point(2.0, 4.0, "c07", true),
            point(7.0, 4.0, "hidden", false),
            point(10.0, 5.0, "corner", false),
            point(5.0, 2.0, "c12", true),
        ],
        front_label: "non-dominated".into(),
    }
}

/// Centre of the pixels of colour `c` inside the box `x0..=x1` × `y0..=y1`.
fn blob_centre(
    img: &RgbImage,
    c: [u8; 3],
    (x0, x1): (u32, u32),
    (y0, y1): (u32, u32),
) -> (f64, f64) {
    let hits: Vec<(u32, u32)> = (x0..=x1)
        .flat_map(|x| (y0..=y1).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0 == c)
        .collect();
    assert!(!hits.is_empty(), "no blob of {c:?}");
    let lo_x = hits.iter().map(|p| p.0).min().unwrap();
    let hi_x = hits.iter().map(|p| p.0).max().unwrap();
    let lo_y = hits.iter().map(|p| p.1).min().unwrap();
    let hi_y = hits.iter().map(|p| p.1).max().unwrap();
    (f64::from(lo_x + hi_x) / 2.0, f64::from(lo_y + hi_y) / 2.0)
}

#[test]
fn scatter_highlights_joins_and_labels_the_front() {
    let (w, h) = (900, 600);
    let p = designs();
    let (png, svg) = scatter_plot(&p, w, h).expect("scatter renders");
    dump("scatter.png", &png);
    dump("scatter.svg", svg.as_bytes());
    let img = decode(&png, w, h);

    // Locate the corner designs: bottom-left, bottom-right and top-left (the legend is at the
    // top right).
    let hits: Vec<(u32, u32)> = img
        .enumerate_pixels()
        .filter(|(_, _, p)| p.0 == DESIGN_COLOUR)
        .map(|(x, y, _)| (x, y))
        .collect();
    let left = hits.iter().map(|p| p.0).min().unwrap();
    let bottom = hits.iter().map(|p| p.1).max().unwrap();
    let right = hits
        .iter()
        .filter(|p| p.1 + 12 > bottom)
        .map(|p| p.0)
        .max()
        .unwrap();
    let top = hits
        .iter()
        .filter(|p| p.0 < left + 12)
        .map(|p| p.1)
        .min()
        .unwrap();
    let bl = blob_centre(
        &img,
        DESIGN_COLOUR,
        (left, left + 12),
        (bottom - 12, bottom),
    );
    let br = blob_centre(
        &img,
        DESIGN_COLOUR,
        (right - 12, right),
        (bottom - 12, bottom),
    );
    let tl = blob_centre(&img, DESIGN_COLOUR, (left, left + 12), (top, top + 12));
    assert!(br.0 - bl.0 > f64::from(w) / 3.0 && bl.1 - tl.1 > f64::from(h) / 3.0);
    let px = |x: f64, y: f64| {
        (
            (bl.0 + x / 10.0 * (br.0 - bl.0)).round() as u32,
            (bl.1 - y / 5.0 * (bl.1 - tl.1)).round() as u32,
        )
    };

    // Highlighted points: larger, in the front colour.
    for (x, y) in [(2.0, 4.0), (5.0, 2.0), (8.0, 1.0)] {
        let (cx, cy) = px(x, y);
        assert_eq!(
            img.get_pixel(cx, cy).0,
            FRONT_COLOUR,
            "centre of ({x}, {y})"
        );
        assert_eq!(
            img.get_pixel(cx + 4, cy).0,
            FRONT_COLOUR,
            "radius of ({x}, {y})"
        );
    }
    // An ordinary point: small, in the design colour.
    let (cx, cy) = px(7.0, 4.0);
    assert_eq!(img.get_pixel(cx, cy).0, DESIGN_COLOUR);
    assert_ne!(img.get_pixel(cx + 5, cy).0, DESIGN_COLOUR);
    // Joined in order of x: (2, 4)–(5, 2)–(8, 1), not in input order (8, 1)–(2, 4).
    assert!(
        near(&img, px(3.5, 3.0), 2, FRONT_COLOUR),
        "segment (2, 4)–(5, 2)"
    );
    assert!(
        near(&img, px(6.5, 1.5), 2, FRONT_COLOUR),
        "segment (5, 2)–(8, 1)"
    );
    assert!(
        !near(&img, px(5.0, 2.5), 2, FRONT_COLOUR),
        "no segment (8, 1)–(2, 4)"
    );

    for text in [
        "Designs",
        "mass",
        "max λ amplitude",
        "designs",
        "non-dominated",
        "c03",
        "c07",
        "c12",
    ] {
        assert_has_text(&svg, text);
    }
    assert!(!svg_texts(&svg)
        .iter()
        .any(|t| t == "hidden" || t == "corner"));
}

#[test]
fn scatter_without_front_and_with_one_point_renders() {
    let mut p = designs();
    for q in &mut p.points {
        q.highlighted = false;
    }
    p.front_label.clear();
    let (png, svg) = scatter_plot(&p, 600, 400).expect("renders");
    let img = decode(&png, 600, 400);
    assert_eq!(count_colour(&img, FRONT_COLOUR), 0);
    assert_has_text(&svg, "designs");
    assert!(!svg_texts(&svg).iter().any(|t| t == "non-dominated"));

    let mut one = designs();
    one.points.truncate(3);
    one.points.drain(..2);
    let (png, svg) = scatter_plot(&one, 400, 300).expect("one point renders");
    let img = decode(&png, 400, 300);
    assert!(count_colour(&img, FRONT_COLOUR) > 20);
    assert_has_text(&svg, "c03");
}

#[test]
fn scatter_rejects_bad_input() {
    let good = designs();

    let mut p = good.clone();
    p.points.clear();
    match scatter_plot(&p, 800, 600) {
        Err(PlotError::Empty { what }) => assert_eq!(what, "points"),
        other => panic!("expected Empty, got {other:?}"),
    }

    let mut p = good.clone();
    p.points[2].y = f64::NAN;
    match scatter_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "points[2].y"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.points[0].x = f64::NEG_INFINITY;
    match scatter_plot(&p, 800, 600) {
        Err(PlotError::NonFinite { what, .. }) => assert_eq!(what, "points[0].x"),
        other => panic!("expected NonFinite, got {other:?}"),
    }

    let mut p = good.clone();
    p.front_label = String::new();
    match scatter_plot(&p, 800, 600) {
        Err(PlotError::Invalid { what, .. }) => assert_eq!(what, "front_label"),
        other => panic!("expected Invalid, got {other:?}"),
    }

    assert!(matches!(
        scatter_plot(&good, 800, 9000),
        Err(PlotError::Size { .. })
    ));

    let mut p = good;
    p.points[0].x = -f64::MAX;
    p.points[1].x = f64::MAX;
    assert!(scatter_plot(&p, 800, 600).is_err());
}
