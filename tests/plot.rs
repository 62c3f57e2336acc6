//! Tests of the PNG plotting module.

use std::io::Cursor;

use isph_r::plot::{Figure, GREY_COLOUR, Image, NAN_COLOUR, PALETTE, Snapshot, colormap};

fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("png frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("isph_r_plot_test_{}_{name}", std::process::id()))
}

fn is_reddish(c: [u8; 3]) -> bool {
    c[0] > 150 && c[1] < 110 && c[2] < 110
}

fn is_dark(c: [u8; 3]) -> bool {
    c.iter().all(|&v| v < 90)
}

/// Whether any pixel within `r` of `(x, y)` satisfies `f`.
fn near(img: &Image, x: f64, y: f64, r: i64, f: impl Fn([u8; 3]) -> bool) -> bool {
    let (cx, cy) = (x.round() as i64, y.round() as i64);
    (cy - r..=cy + r).any(|y| {
        (cx - r..=cx + r).any(|x| {
            x >= 0
                && y >= 0
                && (x as u32) < img.width
                && (y as u32) < img.height
                && f(img.pixel(x as u32, y as u32))
        })
    })
}

fn count(img: &Image, x0: u32, y0: u32, x1: u32, y1: u32, f: impl Fn([u8; 3]) -> bool) -> usize {
    let mut n = 0;
    for y in y0..y1.min(img.height) {
        for x in x0..x1.min(img.width) {
            if f(img.pixel(x, y)) {
                n += 1;
            }
        }
    }
    n
}

fn demo_figure() -> Figure {
    let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
    let sim: Vec<(f64, f64)> = t.iter().map(|&t| (t, 0.02 * (3.0 * t).sin())).collect();
    let exp: Vec<(f64, f64)> = t
        .iter()
        .step_by(10)
        .map(|&t| (t, 0.021 * (3.0 * t - 0.1).sin()))
        .collect();
    Figure::new("Wave gauge 1", "t (s)", "eta (m)")
        .line("ISPH_R", &sim)
        .markers("experiment", &exp)
}

fn demo_snapshot_data() -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<bool>) {
    let dx = 0.02;
    let (mut x, mut y, mut p, mut g) = (vec![], vec![], vec![], vec![]);
    for i in 0..40 {
        for j in 0..30 {
            let (px, py) = (0.01 + i as f64 * dx, 0.01 + j as f64 * dx);
            x.push(px);
            y.push(py);
            p.push(1000.0 * 9.81 * (0.6 - py));
            g.push(false);
        }
    }
    for i in -3..80 {
        for k in 1..=3 {
            x.push(0.01 + i as f64 * dx);
            y.push(0.01 - k as f64 * dx);
            p.push(0.0);
            g.push(true);
        }
    }
    for j in 0..40 {
        for k in 1..=3 {
            x.push(0.01 - k as f64 * dx);
            y.push(0.01 + j as f64 * dx);
            p.push(0.0);
            g.push(true);
        }
    }
    p[700] = f64::NAN;
    (x, y, p, g)
}

#[test]
fn save_png_writes_decodable_file_of_right_size() {
    let path = temp_path("figure.png");
    demo_figure().save_png(&path, 640, 400).unwrap();
    let (w, h, data) = decode(&std::fs::read(&path).unwrap());
    std::fs::remove_file(&path).ok();
    assert_eq!((w, h), (640, 400));
    assert_eq!(data.len(), 640 * 400 * 3);
    // Not blank: white background plus something drawn.
    assert_eq!(&data[..3], &[255, 255, 255]);
    assert!(data.chunks(3).any(|c| c != [255, 255, 255]));

    let (x, y, p, g) = demo_snapshot_data();
    let snap = Snapshot {
        title: "t = 0.00 s",
        x: &x,
        y: &y,
        value: &p,
        value_label: "p (Pa)",
        bounds: [-0.1, 1.65, -0.1, 0.9],
        radius_m: 0.01,
        value_range: None,
        grey: Some(&g),
    };
    let path = temp_path("snapshot.png");
    snap.save_png(&path, 700).unwrap();
    let (w, h, _) = decode(&std::fs::read(&path).unwrap());
    std::fs::remove_file(&path).ok();
    assert_eq!((w, h), (700, snap.height(700)));
    let img = snap.render(700);
    assert_eq!((img.width, img.height), (w, h));
    assert_eq!(img.encode_png().map(|b| decode(&b).2).unwrap(), img.rgb);
}

#[test]
fn first_line_is_red_along_the_diagonal_only() {
    let fig = Figure::new("diagonal", "x (m)", "y (m)").line("", &[(0.0, 0.0), (1.0, 1.0)]);
    let (w, h) = (600, 400);
    let img = fig.render(w, h);
    assert!(is_reddish(PALETTE[0]));
    let a = fig.plot_area(w, h);
    assert!(a.width() > 300 && a.height() > 200, "{a:?}");
    // The data span the plot diagonal (equal padding on both axes).
    for k in 1..10 {
        let f = k as f64 / 10.0;
        let x = a.left as f64 + f * (a.width() - 1) as f64;
        let y = (a.bottom - 1) as f64 - f * (a.height() - 1) as f64;
        assert!(near(&img, x, y, 3, is_reddish), "no line near ({x}, {y})");
        // Auto range: 5% padding either side of 0..1.
        let d = -0.05 + 1.1 * f;
        let (px, py) = fig.data_to_pixel(w, h, d, d).unwrap();
        assert!((px - x).abs() < 2.0 && (py - y).abs() < 2.0);
    }
    // Nothing red in the top-left quarter or outside the plot area.
    let n = count(
        &img,
        a.left,
        a.top,
        a.left + a.width() / 3,
        a.top + a.height() / 3,
        is_reddish,
    );
    assert_eq!(n, 0, "line colour in the top-left corner of the plot");
    let outside = (0..img.height)
        .flat_map(|y| (0..img.width).map(move |x| (x, y)))
        .filter(|&(x, y)| !a.contains(x, y) && is_reddish(img.pixel(x, y)))
        .count();
    assert_eq!(outside, 0);
    // Lines are at least 2 px thick: crossing a row, the line covers >= 2 px.
    let y = (a.top + a.bottom) / 2;
    let run = (a.left..a.right)
        .filter(|&x| is_reddish(img.pixel(x, y)))
        .count();
    assert!(run >= 2, "line {run} px thick");
}

#[test]
fn legend_and_second_series_get_distinct_colours() {
    let fig = Figure::new("two", "t (s)", "p (Pa)")
        .line("sim", &[(0.0, 0.0), (1.0, 1.0)])
        .markers("exp", &[(0.0, 1.0), (0.5, 0.5), (1.0, 0.0)]);
    let img = fig.render(800, 500);
    assert_ne!(PALETTE[0], PALETTE[1]);
    let (x, y) = fig.data_to_pixel(800, 500, 0.5, 0.5).unwrap();
    assert!(near(&img, x, y, 6, |c| c == PALETTE[1]));
    // The legend shows both colours somewhere.
    assert!(img.rgb.chunks(3).any(|c| c == PALETTE[1]));
}

#[test]
fn log_log_drops_non_positive_points() {
    let pts = [
        (-1.0, 5.0),
        (0.0, 1.0),
        (1e-3, 1e-2),
        (1e-2, 0.0),
        (1e-1, 1e-1),
        (1.0, -3.0),
        (10.0, 10.0),
        (f64::NAN, 1.0),
    ];
    let fig = Figure::new("convergence", "dx (m)", "error (-)")
        .log_log()
        .markers("err", &pts)
        .line("slope 1", &[(1e-3, 1e-2), (10.0, 100.0)]);
    let img = fig.render(640, 480);
    assert!(fig.data_to_pixel(640, 480, 0.0, 1.0).is_none());
    assert!(fig.data_to_pixel(640, 480, -1.0, 5.0).is_none());
    let a = fig.plot_area(640, 480);
    // The kept points fix the range: 1e-3 and 10 land near the plot edges.
    let (x0, _) = fig.data_to_pixel(640, 480, 1e-3, 1e-2).unwrap();
    let (x1, _) = fig.data_to_pixel(640, 480, 10.0, 10.0).unwrap();
    assert!(x0 > a.left as f64 && x0 < a.left as f64 + 0.1 * a.width() as f64);
    assert!(x1 < a.right as f64 && x1 > a.right as f64 - 0.1 * a.width() as f64);
    let (x, y) = fig.data_to_pixel(640, 480, 1e-1, 1e-1).unwrap();
    assert!(near(&img, x, y, 6, |c| c == PALETTE[0]));

    // Nothing drawable at all.
    let empty = Figure::new("none", "x", "y")
        .log_log()
        .line("bad", &[(0.0, 1.0), (-1.0, -1.0)]);
    let img = empty.render(300, 200);
    assert_eq!((img.width, img.height), (300, 200));
}

#[test]
fn hot_particle_gets_top_colour() {
    let x = [0.2, 0.5, 0.8];
    let y = [0.5, 0.5, 0.5];
    let v = [0.0, 0.0, 10.0];
    let snap = Snapshot {
        title: "hot",
        x: &x,
        y: &y,
        value: &v,
        value_label: "p (Pa)",
        bounds: [0.0, 1.0, 0.0, 1.0],
        radius_m: 0.02,
        value_range: None,
        grey: None,
    };
    let img = snap.render(600);
    let at = |x: f64, y: f64| {
        let (px, py) = snap.to_pixel(600, x, y);
        img.pixel(px.round() as u32, py.round() as u32)
    };
    assert_eq!(at(0.8, 0.5), colormap(1.0));
    assert_eq!(at(0.2, 0.5), colormap(0.0));
    assert_ne!(colormap(1.0), colormap(0.0));
    // Empty space in the plot stays light.
    let bg = at(0.5, 0.9);
    assert!(bg.iter().all(|&c| c > 200), "{bg:?}");
    // Equal aspect: a unit square domain gives a square plot area.
    let a = snap.plot_area(600);
    assert!(a.width().abs_diff(a.height()) <= 1, "{a:?}");
    // The colour bar's top colour appears right of the plot.
    let bar = count(&img, a.right, 0, img.width, img.height, |c| {
        c == colormap(1.0)
    });
    assert!(bar >= 10, "{bar}");
}

#[test]
fn grey_and_non_finite_particles() {
    let x = [0.1, 0.4, 0.7, 0.9];
    let y = [0.1, 0.2, 0.3, 0.4];
    let v = [f64::NAN, 1.0, f64::INFINITY, 2.0];
    let grey = [false, true, false, false];
    let snap = Snapshot {
        title: "",
        x: &x,
        y: &y,
        value: &v,
        value_label: "",
        bounds: [0.0, 1.0, 0.0, 0.5],
        radius_m: 0.01,
        value_range: None,
        grey: Some(&grey),
    };
    let img = snap.render(500);
    let at = |x: f64, y: f64| {
        let (px, py) = snap.to_pixel(500, x, y);
        img.pixel(px.round() as u32, py.round() as u32)
    };
    assert_eq!(at(0.1, 0.1), NAN_COLOUR);
    assert_eq!(at(0.4, 0.2), GREY_COLOUR);
    assert_eq!(at(0.7, 0.3), NAN_COLOUR);
    // Only one finite, non-grey value: a range around it, no panic.
    let _ = at(0.9, 0.4);

    // All NaN, empty, degenerate bounds, fixed equal range, tiny width.
    let nan = [f64::NAN; 4];
    for (vals, bounds, range, width) in [
        (&nan[..], [0.0, 1.0, 0.0, 1.0], None, 400),
        (&nan[..], [f64::NAN, 1.0, 1.0, 1.0], Some((3.0, 3.0)), 50),
        (&v[..], [1.0, 0.0, 0.5, 0.0], Some((f64::NAN, 1.0)), 1),
    ] {
        let s = Snapshot {
            value: vals,
            bounds,
            value_range: range,
            ..snap
        };
        let img = s.render(width);
        assert_eq!(img.rgb.len(), (img.width * img.height * 3) as usize);
    }
    let empty = Snapshot {
        x: &[],
        y: &[],
        value: &[],
        grey: None,
        ..snap
    };
    let img = empty.render(300);
    assert_eq!(img.width, 300);
}

#[test]
fn nan_points_in_figures_do_not_panic() {
    let fig = Figure::new("nan", "x", "y")
        .line(
            "a",
            &[
                (0.0, f64::NAN),
                (1.0, 2.0),
                (f64::INFINITY, 3.0),
                (2.0, 1.0),
            ],
        )
        .markers("b", &[(f64::NAN, f64::NAN)])
        .line("empty", &[]);
    let img = fig.render(400, 300);
    assert_eq!((img.width, img.height), (400, 300));
    // A single finite point is still drawn.
    let one = Figure::new("one", "x", "y").line("", &[(1.0, 1.0)]);
    let img = one.render(400, 300);
    let (x, y) = one.data_to_pixel(400, 300, 1.0, 1.0).unwrap();
    assert!(near(&img, x, y, 2, is_reddish));
    // All-equal values, empty figure, fixed ranges reversed or degenerate,
    // tiny and huge-text images.
    let flat = Figure::new("flat", "x", "y").line("", &[(0.0, 5.0), (1.0, 5.0)]);
    flat.render(400, 300);
    Figure::new("", "", "").render(400, 300);
    Figure::new("r", "x", "y")
        .x_range(1.0, 0.0)
        .y_range(2.0, 2.0)
        .line("", &[(0.5, 2.0)])
        .render(400, 300);
    let long = "a very long title that cannot possibly fit in a small image at all";
    let img = Figure::new(long, long, long)
        .line(long, &[(0.0, 0.0), (1.0, 1e300)])
        .render(40, 30);
    assert_eq!(img.rgb.len(), 40 * 30 * 3);
    Figure::new("zero", "x", "y").render(0, 0);
}

#[test]
fn title_is_drawn_in_title_band() {
    let (w, h) = (640, 400);
    let titled = Figure::new("Free-surface elevation", "t (s)", "eta (m)")
        .line("", &[(0.0, 0.0), (1.0, 1.0)]);
    let img = titled.render(w, h);
    let a = titled.plot_area(w, h);
    let cx = (a.left + a.right) / 2;
    let band = count(&img, cx - 100, 0, cx + 100, a.top, is_dark);
    assert!(band > 50, "only {band} dark title pixels");

    let untitled = Figure::new("", "t (s)", "eta (m)").line("", &[(0.0, 0.0), (1.0, 1.0)]);
    let img = untitled.render(w, h);
    let a = untitled.plot_area(w, h);
    let cx = (a.left + a.right) / 2;
    assert_eq!(
        count(&img, cx - 100, 0, cx + 100, a.top.min(10), is_dark),
        0
    );
}

/// Writes example images for a person to look at:
/// `cargo test --test plot -- --ignored demo`.
#[test]
#[ignore]
fn demo() {
    demo_figure()
        .save_png(std::path::Path::new("/tmp/plot_demo_figure.png"), 1000, 600)
        .unwrap();
    let dx: Vec<f64> = vec![0.04, 0.02, 0.01, 0.005, 0.0025];
    let err: Vec<(f64, f64)> = dx.iter().map(|&d| (d, 3.0 * d * d + 0.1 * d)).collect();
    let slope: Vec<(f64, f64)> = dx.iter().map(|&d| (d, 2.0 * d * d)).collect();
    Figure::new("Convergence", "dx (m)", "L2 error (m)")
        .log_log()
        .markers("ISPH_R", &err)
        .line("2nd order", &slope)
        .save_png(std::path::Path::new("/tmp/plot_demo_loglog.png"), 800, 600)
        .unwrap();
    let (x, y, p, g) = demo_snapshot_data();
    Snapshot {
        title: "Dam break, t = 0.00 s",
        x: &x,
        y: &y,
        value: &p,
        value_label: "p (Pa)",
        bounds: [-0.1, 1.65, -0.1, 0.9],
        radius_m: 0.01,
        value_range: None,
        grey: Some(&g),
    }
    .save_png(std::path::Path::new("/tmp/plot_demo_snapshot.png"), 1000)
    .unwrap();
    demo_figure()
        .save_png(std::path::Path::new("/tmp/plot_demo_small.png"), 480, 320)
        .unwrap();
    // A long, shallow tank with many particles.
    let dx = 0.01;
    let (mut x, mut y, mut p) = (vec![], vec![], vec![]);
    for i in 0..1000 {
        for j in 0..70 {
            let (px, py) = (
                i as f64 * dx,
                j as f64 * dx + 0.02 * (i as f64 * 0.02).sin(),
            );
            x.push(px);
            y.push(py);
            p.push(1000.0 * 9.81 * (0.7 - py));
        }
    }
    let t0 = std::time::Instant::now();
    Snapshot {
        title: "Wave tank, t = 12.50 s",
        x: &x,
        y: &y,
        value: &p,
        value_label: "p (Pa)",
        bounds: [0.0, 10.0, -0.1, 1.0],
        radius_m: dx / 2.0,
        value_range: Some((0.0, 7000.0)),
        grey: None,
    }
    .save_png(std::path::Path::new("/tmp/plot_demo_tank.png"), 1400)
    .unwrap();
    eprintln!("tank snapshot of {} particles: {:?}", x.len(), t0.elapsed());
    let long: Vec<(f64, f64)> = (0..1_000_000)
        .map(|i| (i as f64 * 1e-5, (i as f64 * 1e-4).sin()))
        .collect();
    let t0 = std::time::Instant::now();
    Figure::new("1e6 points", "t (s)", "eta (m)")
        .line("sim", &long)
        .save_png(std::path::Path::new("/tmp/plot_demo_long.png"), 1000, 600)
        .unwrap();
    eprintln!("1e6-point figure: {:?}", t0.elapsed());
}
