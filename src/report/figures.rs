//! The paper's figures, regenerated from run directories, each as SVG and PNG with the CSV
//! behind it:
//!
//! - Fig. 1: φ vs Γ for N = 3…9 and disks, both branches (filled = decreasing Γ, open =
//!   increasing), error bars = SEM, the paper's colours;
//! - Fig. 2: φ_min vs N (tilers marked, a guide line through the others, disks dashed);
//! - Fig. 3: one panel per N = 9…20, decreasing branch red, increasing blue, disks brown in the
//!   last panel;
//! - Fig. 4: N = 14 on the fine schedule: (a) increasing, (b) decreasing Γ, each realization in
//!   its own colour and the coarse N = 14 data in black;
//! - Fig. 5: Δφ vs φ per shape, with a running average (red) and arrows in the direction of
//!   increasing Γ;
//! - Fig. 6 (beyond the paper): the slab's mean pressure from the resting contact forces vs φ
//!   per shape, the two sides of Γ_min in two colours.
//!
//! Only shapes present in the data are drawn; a figure with nothing to show says so in place.

use super::{LevelRow, Role, RunData, register_font};
use crate::outpath::{self, Target};
use crate::protocol::schedule::Branch;
use crate::rundir::RunError;
use crate::shape::ShapeKind;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::PathBuf;

type R = Result<(), String>;

fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// The paper's colours (Fig. 1 caption), with yellow darkened to be visible on white.
pub fn shape_colour(s: ShapeKind) -> RGBColor {
    match s {
        ShapeKind::Polygon(3) => RGBColor(148, 0, 211), // violet
        ShapeKind::Polygon(4) => RGBColor(220, 0, 0),   // red
        ShapeKind::Polygon(5) => RGBColor(0, 150, 0),   // green
        ShapeKind::Polygon(6) => RGBColor(0, 0, 230),   // blue
        ShapeKind::Polygon(7) => RGBColor(200, 160, 0), // yellow
        ShapeKind::Polygon(8) => RGBColor(0, 170, 190), // cyan
        ShapeKind::Polygon(9) => RGBColor(210, 0, 210), // magenta
        ShapeKind::Disk => RGBColor(0, 0, 0),           // black
        ShapeKind::Polygon(n) => {
            // Others: a spread of greys-to-teal, only used where the paper gives no colour.
            let t = (n as u32 % 12) * 18;
            RGBColor(40 + t as u8 / 2, 90, 120 + t as u8 / 3)
        }
    }
}

const BROWN: RGBColor = RGBColor(150, 75, 0);
const DOWN: RGBColor = RGBColor(220, 0, 0);
const UP: RGBColor = RGBColor(0, 0, 230);
const X_LABEL: &str = "Γ  (tap intensity v₀ in units of √(rg))";
const Y_LABEL: &str = "φ  (packing fraction)";

/// Draw one figure by `$draw(&root, data)` as SVG and PNG, in memory, and write both
/// atomically into the directory target `$dir` as `$name.svg` and `$name.png`.
macro_rules! save_both {
    ($dir:expr, $banner:expr, $name:expr, $size:expr, $draw:ident, $data:expr) => {{
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, $size).into_drawing_area();
            root.fill(&WHITE).map_err(err).map_err(RunError::Failed)?;
            $draw(&root, $data).map_err(RunError::Failed)?;
            mark(&root, $banner).map_err(RunError::Failed)?;
            root.present().map_err(err).map_err(RunError::Failed)?;
        }
        let t = $dir.file_in(format!("{}.svg", $name), "--out")?;
        outpath::write_atomic(&t, svg.as_bytes())?;
        let (w, h): (u32, u32) = $size;
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, $size).into_drawing_area();
            root.fill(&WHITE).map_err(err).map_err(RunError::Failed)?;
            $draw(&root, $data).map_err(RunError::Failed)?;
            mark(&root, $banner).map_err(RunError::Failed)?;
            root.present().map_err(err).map_err(RunError::Failed)?;
        }
        let t = $dir.file_in(format!("{}.png", $name), "--out")?;
        outpath::write_atomic(&t, &png_bytes(&rgb, $size).map_err(RunError::Failed)?)?;
    }};
}

/// A draft's banner across the top of a figure (`figures --partial`): nothing when `None`.
fn mark<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, banner: Option<&str>) -> R {
    let Some(b) = banner else {
        return Ok(());
    };
    let style = ("sans-serif", 20).into_font().color(&RED);
    root.draw(&Text::new(b.to_string(), (8, 4), style))
        .map_err(err)
}

/// An RGB image (8 bits a channel, rows top to bottom) as PNG bytes.
pub fn png_bytes(rgb: &[u8], size: (u32, u32)) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, size.0, size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Adaptive filtering, as plotters' own encoder (the image crate) does: plots are
        // flat colour, which the filters turn into runs that deflate well.
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        enc.set_compression(png::Compression::Best);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(bytes)
}

/// The file names [`write_all`] writes into its directory (checked before any work).
pub fn output_names() -> Vec<String> {
    let mut v = Vec::new();
    for i in 1..=6 {
        for ext in ["csv", "svg", "png"] {
            v.push(format!("fig{i}.{ext}"));
        }
    }
    v
}

/// The runs each figure shows: the coarse runs (one per shape; an ensemble of K > 1 piles as
/// one run of its mean curve, see [`ensemble_run`]) and Fig. 4's N = 14 fine runs.
struct Sets {
    coarse: Vec<RunData>,
    fine: Vec<RunData>,
    /// Piles per shape (the most of any shape).
    piles: usize,
}

impl Sets {
    fn of(runs: &[RunData]) -> Sets {
        let groups = super::curves::group(runs, super::curves::Kind::Coarse);
        let piles = groups.iter().map(Vec::len).max().unwrap_or(1);
        let coarse = groups.iter().map(|g| ensemble_run(g)).collect();
        // Fig. 4 is N = 14's; fine runs of other shapes (a preset's transition onset) are the
        // summary's.
        let fine = runs
            .iter()
            .filter(|r| matches!(r.role, Role::Fine(_)) && r.shape == ShapeKind::Polygon(14))
            .cloned()
            .collect();
        Sets {
            coarse,
            fine,
            piles,
        }
    }
    fn coarse(&self, f: impl Fn(ShapeKind) -> bool) -> Vec<&RunData> {
        self.coarse.iter().filter(|r| f(r.shape)).collect()
    }
    fn fig1(&self) -> Vec<&RunData> {
        self.coarse(|s| matches!(s, ShapeKind::Polygon(3..=9) | ShapeKind::Disk))
    }
    fn fig3(&self) -> Vec<&RunData> {
        self.coarse(|s| matches!(s, ShapeKind::Polygon(9..=20) | ShapeKind::Disk))
    }
    fn fig4(&self) -> (Vec<&RunData>, Option<&RunData>) {
        (
            self.fine.iter().collect(),
            self.coarse
                .iter()
                .find(|r| r.shape == ShapeKind::Polygon(14)),
        )
    }
}

/// One shape's K piles as one run of their mean curve: per level (measured in every pile) the
/// mean of the piles' means, `sem` and `sem_corr` the error between piles (never below the
/// piles' own SEMs combined, `ensemble::across_piles`), Δφ and the stress the piles' means;
/// named `<pile 1> ×K`. One pile is itself.
pub fn ensemble_run(piles: &[&RunData]) -> RunData {
    let first = piles[0].clone();
    if piles.len() == 1 {
        return first;
    }
    let mean = |f: &dyn Fn(&LevelRow) -> f64, rows: &[&LevelRow]| {
        rows.iter().map(|r| f(r)).sum::<f64>() / rows.len() as f64
    };
    let levels = first
        .levels
        .iter()
        .filter_map(|l| {
            let rows: Vec<&LevelRow> = piles
                .iter()
                .map(|r| r.levels.iter().find(|x| x.level == l.level && x.n > 0))
                .collect::<Option<_>>()?;
            let est = |v: &dyn Fn(&LevelRow) -> f64, w: &dyn Fn(&LevelRow) -> f64| {
                let (v, w): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (v(r), w(r))).unzip();
                super::ensemble::across_piles(&v, &w)
            };
            let phi = est(&|r| r.mean, &|r| r.sem_corr);
            let area = est(&|r| r.mean_area, &|r| r.sem_area);
            let stress = rows
                .iter()
                .map(|r| r.stress)
                .collect::<Option<Vec<_>>>()
                .map(|st| {
                    let pressure: Vec<f64> = st.iter().map(|s| s.pressure).collect();
                    let sems: Vec<f64> = st.iter().map(|s| s.sem_pressure).collect();
                    let m = |f: fn(&crate::rundir::levels::LevelStress) -> f64| {
                        st.iter().map(f).sum::<f64>() / st.len() as f64
                    };
                    crate::rundir::levels::LevelStress {
                        xx: m(|s| s.xx),
                        xy: m(|s| s.xy),
                        yy: m(|s| s.yy),
                        pressure: m(|s| s.pressure),
                        std_pressure: m(|s| s.std_pressure),
                        sem_pressure: super::ensemble::across_piles(&pressure, &sems).se,
                    }
                });
            Some(LevelRow {
                n: rows.iter().map(|r| r.n).min().unwrap_or(0),
                mean: phi.value,
                std: mean(&|r| r.std, &rows),
                sem: phi.se,
                mean_area: area.value,
                std_area: mean(&|r| r.std_area, &rows),
                sem_area: area.se,
                unsettled: rows.iter().map(|r| r.unsettled).sum(),
                tau: None,
                sem_corr: phi.se,
                thin: rows.iter().map(|r| r.thin).sum(),
                stress,
                ..l.clone()
            })
        })
        .collect();
    RunData {
        name: format!("{} ×{}", first.name, piles.len()),
        levels,
        ..first
    }
}

/// The CSV behind each figure (name, text), as [`write_all`] writes them.
pub fn csvs(runs: &[RunData]) -> Vec<(String, String)> {
    let sets = Sets::of(runs);
    let k = sets.piles;
    let (fine, c14) = sets.fig4();
    let mut f4 = fine;
    f4.extend(c14);
    vec![
        ("fig1".into(), curves_csv(&sets.fig1(), k)),
        (
            "fig2".into(),
            fig2_csv(&phi_min_table(&sets.coarse(|_| true))),
        ),
        ("fig3".into(), curves_csv(&sets.fig3(), k)),
        ("fig4".into(), curves_csv(&f4, k)),
        ("fig5".into(), fluctuations_csv(&sets.coarse(|_| true))),
        ("fig6".into(), stress_csv(&sets.coarse(|_| true))),
    ]
}

/// Every figure into the directory target `out` (fig1.svg, fig1.png, fig1.csv, …; see
/// [`output_names`]), each file written atomically; the files written.
/// With `banner`, every figure carries it across its top (a partial draft's problems).
pub fn write_all(
    runs: &[RunData],
    out: &Target,
    banner: Option<&str>,
) -> Result<Vec<PathBuf>, RunError> {
    register_font();
    outpath::create_dirs(out)?;
    let mut files = Vec::new();
    for (name, text) in csvs(runs) {
        let t = out.file_in(format!("{name}.csv"), "--out")?;
        outpath::write_atomic(&t, text.as_bytes())?;
        files.push(t.shown);
    }
    let sets = Sets::of(runs);
    let coarse = sets.coarse(|_| true);
    save_both!(out, banner, "fig1", (1400, 1000), draw_fig1, &sets.fig1());
    save_both!(
        out,
        banner,
        "fig2",
        (1100, 800),
        draw_fig2,
        &phi_min_table(&coarse)
    );
    save_both!(out, banner, "fig3", (1600, 1200), draw_fig3, &sets.fig3());
    save_both!(out, banner, "fig4", (1500, 700), draw_fig4, &sets.fig4());
    save_both!(out, banner, "fig5", (1600, 1200), draw_fig5, &coarse);
    save_both!(out, banner, "fig6", (1600, 1200), draw_fig6, &coarse);
    for i in 1..=6 {
        files.push(out.shown.join(format!("fig{i}.svg")));
        files.push(out.shown.join(format!("fig{i}.png")));
    }
    Ok(files)
}

/// The levels of `runs`; with K > 1 piles per shape a last column `piles` (and `sem_phi`,
/// `sem_phi_area` the errors between piles).
fn curves_csv(runs: &[&RunData], piles: usize) -> String {
    let mut s = String::from(
        "run,shape,branch,gamma,n,mean_phi,sem_phi,std_phi,mean_phi_area,sem_phi_area",
    );
    s.push_str(if piles > 1 { ",piles\n" } else { "\n" });
    for r in runs {
        let k = r
            .name
            .rsplit_once(" ×")
            .and_then(|(_, k)| k.parse::<usize>().ok())
            .unwrap_or(1);
        for l in &r.levels {
            let _ = write!(
                s,
                "{},{},{},{:.4},{},{:.10},{:.10},{:.10},{:.10},{:.10}",
                r.name,
                r.shape,
                l.branch,
                l.gamma,
                l.n,
                l.mean,
                l.sem,
                l.std,
                l.mean_area,
                l.sem_area
            );
            s.push_str(&if piles > 1 {
                format!(",{k}\n")
            } else {
                "\n".into()
            });
        }
    }
    s
}

fn fluctuations_csv(runs: &[&RunData]) -> String {
    let mut s = String::from("run,shape,branch,gamma,mean_phi,std_phi\n");
    for r in runs {
        for l in r.levels.iter().filter(|l| l.n > 1) {
            let _ = writeln!(
                s,
                "{},{},{},{:.4},{:.10},{:.10}",
                r.name, r.shape, l.branch, l.gamma, l.mean, l.std
            );
        }
    }
    s
}

/// Γ_min and φ_min (with its SEM) of each coarse run.
pub fn phi_min_table(runs: &[&RunData]) -> Vec<(ShapeKind, f64, f64, f64)> {
    runs.iter()
        .filter_map(|r| {
            let l = r.minimum()?;
            Some((r.shape, l.gamma, l.mean, l.sem))
        })
        .collect()
}

fn fig2_csv(rows: &[(ShapeKind, f64, f64, f64)]) -> String {
    let mut s = String::from("shape,sides,gamma_min,phi_min,sem\n");
    for (k, g, p, e) in rows {
        let sides = match k {
            ShapeKind::Polygon(n) => n.to_string(),
            ShapeKind::Disk => "disk".into(),
        };
        let _ = writeln!(s, "{k},{sides},{g:.4},{p:.10},{e:.10}");
    }
    s
}

/// Axis ranges for a set of level rows: (Γ range, φ range), padded.
fn ranges<'a>(levels: impl Iterator<Item = &'a LevelRow>) -> Option<((f64, f64), (f64, f64))> {
    let (mut g0, mut g1, mut p0, mut p1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for l in levels.filter(|l| l.n > 0) {
        g0 = g0.min(l.gamma);
        g1 = g1.max(l.gamma);
        p0 = p0.min(l.mean - l.sem);
        p1 = p1.max(l.mean + l.sem);
    }
    if g0 > g1 {
        return None;
    }
    let gp = ((g1 - g0) * 0.05).max(0.1);
    let pp = ((p1 - p0) * 0.08).max(0.005);
    Some(((g0 - gp, g1 + gp), (p0 - pp, p1 + pp)))
}

fn nothing<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, what: &str) -> R {
    root.draw(&Text::new(
        format!("no data: {what}"),
        (40, 40),
        ("sans-serif", 26).into_font(),
    ))
    .map_err(err)
}

/// One φ(Γ) curve: markers (filled for decreasing Γ, open for increasing), joined by a line,
/// with SEM error bars.
fn draw_curve<DB: DrawingBackend>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    rows: &[&LevelRow],
    colour: RGBColor,
    filled: bool,
    label: Option<String>,
) -> R {
    let pts: Vec<(f64, f64)> = rows.iter().map(|l| (l.gamma, l.mean)).collect();
    chart
        .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(1)))
        .map_err(err)?;
    chart
        .draw_series(rows.iter().map(|l| {
            ErrorBar::new_vertical(
                l.gamma,
                l.mean - l.sem,
                l.mean,
                l.mean + l.sem,
                colour.stroke_width(1),
                6,
            )
        }))
        .map_err(err)?;
    let style = if filled {
        colour.filled()
    } else {
        colour.stroke_width(2)
    };
    let s = chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 5, style)))
        .map_err(err)?;
    if let Some(label) = label {
        s.label(label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
    }
    Ok(())
}

fn draw_fig1<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[&RunData]) -> R {
    let Some(((g0, g1), (p0, p1))) = ranges(runs.iter().flat_map(|r| r.levels.iter())) else {
        return nothing(root, "Fig. 1 needs runs of N = 3…9 or disks");
    };
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Fig. 1 — φ(Γ), N = 3…9 and disks (filled: Γ decreasing, open: increasing; bars: SEM)",
            ("sans-serif", 26),
        )
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d(g0..g1, p0..p1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(X_LABEL)
        .y_desc(Y_LABEL)
        .label_style(("sans-serif", 20))
        .draw()
        .map_err(err)?;
    for r in runs.iter() {
        let c = shape_colour(r.shape);
        draw_curve(
            &mut chart,
            &r.branch(Branch::Down),
            c,
            true,
            Some(r.label()),
        )?;
        draw_curve(&mut chart, &r.branch(Branch::Up), c, false, None)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 20))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Draws Fig. 2 (long, but one figure step by step: panels, axes, series, labels).
fn draw_fig2<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[(ShapeKind, f64, f64, f64)],
) -> R {
    let polys: Vec<(u8, f64, f64)> = rows
        .iter()
        .filter_map(|&(k, _, p, e)| match k {
            ShapeKind::Polygon(n) => Some((n, p, e)),
            ShapeKind::Disk => None,
        })
        .collect();
    let disk = rows.iter().find(|r| r.0 == ShapeKind::Disk).map(|r| r.2);
    if polys.is_empty() {
        return nothing(root, "Fig. 2 needs polygon runs");
    }
    let (mut p0, mut p1) = (f64::MAX, f64::MIN);
    for &(_, p, e) in &polys {
        p0 = p0.min(p - e);
        p1 = p1.max(p + e);
    }
    if let Some(d) = disk {
        p0 = p0.min(d);
        p1 = p1.max(d);
    }
    let pad = ((p1 - p0) * 0.1).max(0.005);
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Fig. 2 — minimum packing fraction φ_min vs number of vertices",
            ("sans-serif", 26),
        )
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d(2.5f64..20.5, (p0 - pad)..(p1 + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("N  (vertices)")
        .y_desc("φ_min")
        .x_labels(19)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .label_style(("sans-serif", 20))
        .draw()
        .map_err(err)?;
    let tiler = |n: u8| matches!(n, 3 | 4 | 6);
    let guide: Vec<(f64, f64)> = polys
        .iter()
        .filter(|p| !tiler(p.0))
        .map(|&(n, p, _)| (n as f64, p))
        .collect();
    chart
        .draw_series(LineSeries::new(guide, BLUE.stroke_width(2)))
        .map_err(err)?
        .label("guide: non-tilers")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(polys.iter().map(|&(n, p, e)| {
            ErrorBar::new_vertical(n as f64, p - e, p, p + e, BLACK.stroke_width(1), 8)
        }))
        .map_err(err)?;
    chart
        .draw_series(
            polys
                .iter()
                .filter(|p| !tiler(p.0))
                .map(|&(n, p, _)| Circle::new((n as f64, p), 6, BLACK.filled())),
        )
        .map_err(err)?
        .label("polygons")
        .legend(|(x, y)| Circle::new((x + 10, y), 6, BLACK.filled()));
    chart
        .draw_series(
            polys
                .iter()
                .filter(|p| tiler(p.0))
                .map(|&(n, p, _)| Circle::new((n as f64, p), 7, RED.stroke_width(3))),
        )
        .map_err(err)?
        .label("tilers (N = 3, 4, 6)")
        .legend(|(x, y)| Circle::new((x + 10, y), 7, RED.stroke_width(3)));
    if let Some(d) = disk {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(2.5, d), (20.5, d)],
                10,
                6,
                BLACK.stroke_width(1),
            ))
            .map_err(err)?
            .label("disks")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
    }
    // Lower right: φ_min rises with N, so that corner is the empty one (the default, middle
    // right, covered the survey's N = 17–20).
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 20))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Splits a 50-pixel title bar off the top of `root`, writes `text` in it and
/// returns the area below.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
) -> Result<DrawingArea<DB, Shift>, String> {
    let (title, body) = root.split_vertically(50);
    title
        .draw(&Text::new(text, (20, 12), ("sans-serif", 24).into_font()))
        .map_err(err)?;
    Ok(body)
}

fn grid(n: usize) -> (usize, usize) {
    match n {
        0 | 1 => (1, 1),
        2 => (1, 2),
        3 | 4 => (2, 2),
        5 | 6 => (2, 3),
        7..=9 => (3, 3),
        _ => (3, 4),
    }
}

fn draw_fig3<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[&RunData]) -> R {
    let polys: Vec<&&RunData> = runs.iter().filter(|r| r.shape != ShapeKind::Disk).collect();
    let disk = runs.iter().find(|r| r.shape == ShapeKind::Disk);
    if polys.is_empty() {
        return nothing(root, "Fig. 3 needs runs of N = 9…20");
    }
    let body = titled(
        root,
        "Fig. 3 — φ(Γ) for N = 9…20: Γ decreasing (red), increasing (blue); disks (brown) in the last panel",
    )?;
    let Some(((g0, g1), (p0, p1))) = ranges(runs.iter().flat_map(|r| r.levels.iter())) else {
        return nothing(&body, "no averaged levels");
    };
    let panels = body.split_evenly(grid(polys.len()));
    for (i, (area, r)) in panels.iter().zip(&polys).enumerate() {
        let last = i + 1 == polys.len();
        let caption = match (last, disk) {
            (true, Some(_)) => format!("{} and disks (brown)", r.label()),
            _ => r.label(),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 20))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(g0..g1, p0..p1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("Γ")
            .y_desc("φ")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        draw_curve(&mut chart, &r.branch(Branch::Down), DOWN, true, None)?;
        draw_curve(&mut chart, &r.branch(Branch::Up), UP, false, None)?;
        if last {
            if let Some(d) = disk {
                draw_curve(&mut chart, &d.branch(Branch::Down), BROWN, true, None)?;
                draw_curve(&mut chart, &d.branch(Branch::Up), BROWN, false, None)?;
            }
        }
    }
    Ok(())
}

/// Draws Fig. 4 (long, but one figure step by step: axes, a series per realization, labels).
fn draw_fig4<'a, DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &(Vec<&'a RunData>, Option<&'a RunData>),
) -> R {
    let (fine, coarse) = data;
    if fine.is_empty() && coarse.is_none() {
        return nothing(root, "Fig. 4 needs N = 14 runs");
    }
    let (lo, hi) = fine
        .iter()
        .flat_map(|r| r.levels.iter())
        .fold((f64::MAX, f64::MIN), |(a, b), l| {
            (a.min(l.gamma), b.max(l.gamma))
        });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (2.8, 4.0) };
    let window = |l: &&LevelRow| l.gamma >= lo - 0.3 && l.gamma <= hi + 0.3;
    let all: Vec<&LevelRow> = fine
        .iter()
        .flat_map(|r| r.levels.iter())
        .chain(coarse.iter().flat_map(|r| r.levels.iter()))
        .filter(window)
        .collect();
    let Some(((g0, g1), (p0, p1))) = ranges(all.into_iter()) else {
        return nothing(root, "no averaged levels in the window");
    };
    // Headroom above the data for the legend, so it never hides a point.
    let p1 = p1 + (p1 - p0) * 0.3;
    // Room right of the last level: plotters accumulates its tick step in floats and drops
    // the tick at the range's last multiple of the step (Γ = 4.0 here) by one rounding, so
    // the axis must extend past the next one.
    let g1 = g1 + 0.15;
    let body = titled(
        root,
        "Fig. 4 — N = 14, fine ΔΓ: realizations in colour, the coarse schedule in black",
    )?;
    let (left, right) = body.split_horizontally(body.dim_in_pixel().0 / 2);
    let colours = [
        RGBColor(220, 0, 0),
        RGBColor(0, 0, 230),
        RGBColor(0, 150, 0),
        RGBColor(200, 120, 0),
    ];
    for (area, branch, name) in [
        (&left, Branch::Up, "(a) increasing Γ"),
        (&right, Branch::Down, "(b) decreasing Γ"),
    ] {
        let mut chart = ChartBuilder::on(area)
            .caption(name, ("sans-serif", 22))
            .margin(10)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(g0..g1, p0..p1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(X_LABEL)
            .y_desc("φ  (packing fraction)")
            .label_style(("sans-serif", 17))
            .draw()
            .map_err(err)?;
        for (k, r) in fine.iter().enumerate() {
            let rows: Vec<&LevelRow> = r.branch(branch).into_iter().filter(window).collect();
            let label = match r.role {
                Role::Fine(n) => format!("realization {n}"),
                Role::Coarse | Role::Anneal => r.name.clone(),
            };
            draw_curve(
                &mut chart,
                &rows,
                colours[k % colours.len()],
                true,
                Some(label),
            )?;
        }
        if let Some(c) = coarse {
            let rows: Vec<&LevelRow> = c.branch(branch).into_iter().filter(window).collect();
            // No legend entry for a branch the coarse run does not have (quick: down only).
            if !rows.is_empty() {
                draw_curve(&mut chart, &rows, BLACK, false, Some("coarse ΔΓ".into()))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 17))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Draws Fig. 5 (long, but one figure step by step: axes, series, labels).
fn draw_fig5<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[&RunData]) -> R {
    let runs: Vec<&&RunData> = runs
        .iter()
        .filter(|r| r.levels.iter().any(|l| l.n > 1))
        .collect();
    if runs.is_empty() {
        return nothing(root, "Fig. 5 needs levels with at least two averaged taps");
    }
    let body = titled(
        root,
        "Fig. 5 — Δφ (standard deviation) vs φ; red: running average; arrows: increasing Γ",
    )?;
    let panels = body.split_evenly(grid(runs.len()));
    for (area, r) in panels.iter().zip(&runs) {
        let pts: Vec<&LevelRow> = r.levels.iter().filter(|l| l.n > 1).collect();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for l in &pts {
            x0 = x0.min(l.mean);
            x1 = x1.max(l.mean);
            y0 = y0.min(l.std);
            y1 = y1.max(l.std);
        }
        let xp = ((x1 - x0) * 0.1).max(0.002);
        let yp = ((y1 - y0) * 0.15).max(0.0005);
        let mut chart = ChartBuilder::on(area)
            .caption(r.label(), ("sans-serif", 20))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - xp)..(x1 + xp), (y0 - yp).max(0.0)..(y1 + yp))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("φ")
            .y_desc("Δφ")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        let c = shape_colour(r.shape);
        chart
            .draw_series(
                pts.iter()
                    .map(|l| Circle::new((l.mean, l.std), 4, c.filled())),
            )
            .map_err(err)?;
        // Running average over φ (window of 5 neighbours).
        let mut by_phi: Vec<(f64, f64)> = pts.iter().map(|l| (l.mean, l.std)).collect();
        by_phi.sort_by(|a, b| a.0.total_cmp(&b.0));
        let w = 2usize;
        let avg: Vec<(f64, f64)> = (0..by_phi.len())
            .map(|i| {
                let (a, b) = (i.saturating_sub(w), (i + w + 1).min(by_phi.len()));
                let s = &by_phi[a..b];
                (
                    s.iter().map(|p| p.0).sum::<f64>() / s.len() as f64,
                    s.iter().map(|p| p.1).sum::<f64>() / s.len() as f64,
                )
            })
            .collect();
        chart
            .draw_series(LineSeries::new(avg, RED.stroke_width(2)))
            .map_err(err)?;
        // Arrows along increasing Γ (decreasing branch levels sorted by Γ).
        let mut seq: Vec<&LevelRow> = pts
            .iter()
            .copied()
            .filter(|l| l.branch == Branch::Down)
            .collect();
        if seq.len() < 2 {
            seq = pts.clone();
        }
        seq.sort_by(|a, b| a.gamma.total_cmp(&b.gamma));
        for pair in seq.windows(2) {
            let (a, b) = ((pair[0].mean, pair[0].std), (pair[1].mean, pair[1].std));
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![a, b],
                    c.mix(0.5).stroke_width(1),
                )))
                .map_err(err)?;
            let (pa, pb) = (chart.backend_coord(&a), chart.backend_coord(&b));
            arrow_head(root, pa, pb, c)?;
        }
    }
    Ok(())
}

/// Fig. 6's data: per level with a measured stress, φ and the slab's mean stress.
fn stress_csv(runs: &[&RunData]) -> String {
    let mut s = String::from(
        "shape,gamma,branch,side,mean_phi,sem_phi_corr,mean_pressure,sem_pressure_corr,mean_sigma_xx,mean_sigma_yy,mean_sigma_xy\n",
    );
    for r in runs {
        let gmin = gamma_min(r);
        for l in r.levels.iter().filter(|l| l.n > 0) {
            if let (Some(st), Some(g)) = (l.stress, gmin) {
                s.push_str(&format!(
                    "{},{:.4},{},{},{:.10},{:.10},{:.8},{:.8},{:.8},{:.8},{:.8}\n",
                    shape_slug(r.shape),
                    l.gamma,
                    l.branch,
                    side(l.gamma, g),
                    l.mean,
                    l.sem_corr,
                    st.pressure,
                    st.sem_pressure,
                    st.xx,
                    st.yy,
                    st.xy
                ));
            }
        }
    }
    s
}

/// Γ at the level of lowest mean φ (the run's Γ_min), if any level has a φ.
fn gamma_min(r: &RunData) -> Option<f64> {
    r.minimum().map(|l| l.gamma)
}

/// Which side of Γ_min a level is on.
fn side(gamma: f64, gamma_min: f64) -> &'static str {
    if gamma < gamma_min - 1e-9 {
        "low"
    } else if gamma > gamma_min + 1e-9 {
        "high"
    } else {
        "min"
    }
}

/// Draws Fig. 6 (beyond the paper): the slab's mean pressure P = (σ_xx + σ_yy)/2 from the
/// resting contact forces (the force moment tensor per unit area) against φ, per shape,
/// levels below Γ_min in blue and above it in red — states of equal φ on the two sides of
/// φ_min told apart by their stress, as the paper suggests (its ref. on disks).
fn draw_fig6<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[&RunData]) -> R {
    let runs: Vec<&&RunData> = runs
        .iter()
        .filter(|r| r.levels.iter().any(|l| l.n > 0 && l.stress.is_some()))
        .collect();
    if runs.is_empty() {
        return nothing(
            root,
            "Fig. 6 needs levels with a measured stress (runs written before σ was recorded have none)",
        );
    }
    let body = titled(
        root,
        "Fig. 6 — slab pressure P = (σxx + σyy)/2 [m g / r] vs φ; blue: Γ < Γmin, red: Γ > Γmin, black: Γmin",
    )?;
    let panels = body.split_evenly(grid(runs.len()));
    for (area, r) in panels.iter().zip(&runs) {
        let g = gamma_min(r).unwrap_or(f64::NAN);
        let pts: Vec<(f64, f64, f64, &str)> = r
            .levels
            .iter()
            .filter(|l| l.n > 0)
            .filter_map(|l| {
                l.stress
                    .map(|st| (l.mean, st.pressure, st.sem_pressure, side(l.gamma, g)))
            })
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y, e, _) in &pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y - e);
            y1 = y1.max(y + e);
        }
        let xp = ((x1 - x0) * 0.1).max(0.002);
        let yp = ((y1 - y0) * 0.15).max(0.01);
        let mut chart = ChartBuilder::on(area)
            .caption(r.label(), ("sans-serif", 20))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - xp)..(x1 + xp), (y0 - yp)..(y1 + yp))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("φ")
            .y_desc("P [m g / r]")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        for (which, colour) in [("low", BLUE), ("high", RED), ("min", BLACK)] {
            let mine = pts.iter().filter(|p| p.3 == which);
            chart
                .draw_series(mine.clone().map(|&(x, y, e, _)| {
                    ErrorBar::new_vertical(x, y - e, y, y + e, colour.stroke_width(1), 6)
                }))
                .map_err(err)?;
            chart
                .draw_series(mine.map(|&(x, y, _, _)| Circle::new((x, y), 4, colour.filled())))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// A small filled arrowhead at `to`, pointing from `from`, in pixel coordinates.
fn arrow_head<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    from: (i32, i32),
    to: (i32, i32),
    c: RGBColor,
) -> R {
    let (dx, dy) = ((to.0 - from.0) as f64, (to.1 - from.1) as f64);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 4.0 {
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let (mx, my) = (
        to.0 as f64 - ux * 0.4 * len.min(20.0),
        to.1 as f64 - uy * 0.4 * len.min(20.0),
    );
    let tip = (mx + ux * 9.0, my + uy * 9.0);
    let l = (mx - ux * 2.0 - uy * 5.0, my - uy * 2.0 + ux * 5.0);
    let r = (mx - ux * 2.0 + uy * 5.0, my - uy * 2.0 - ux * 5.0);
    let p = |q: (f64, f64)| (q.0.round() as i32, q.1.round() as i32);
    root.draw(&Polygon::new(vec![p(tip), p(l), p(r)], c.filled()))
        .map_err(err)
}

/// A label for a shape in file names and CSVs.
pub fn shape_slug(s: ShapeKind) -> String {
    match s {
        ShapeKind::Polygon(n) => format!("n{n:02}"),
        ShapeKind::Disk => "disk".into(),
    }
}
