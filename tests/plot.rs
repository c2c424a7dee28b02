//! `taskc plot`'s figures for the valve task, the 2-D task with affine frames, the 2-D
//! time-driven task and the joint-space task: each parses as XML, renders with resvg to an
//! image that is not blank, and holds the elements it should (counted by role, since each
//! role has its own grey and width), not a snapshot of its bytes.

mod common;

use std::path::Path;

use taskc_compiler::{FsLoader, Lowered, compile_path};
use taskc_plot::style::Role;
use taskc_plot::{Figure, Given, Kind, Request, SweepPoint, TableRow};
use taskc_runtime::plan::{Role as Split, Solver};
use taskc_runtime::skill::{self, Skill, situation_of};

fn lowered(task: &str) -> Lowered {
    compile_path(Path::new(task), &FsLoader)
        .expect("bundled task")
        .lowered
        .expect("the task lowers")
}

/// The task, its model trained as the task says, and demonstration `demo`.
struct Case {
    lowered: Lowered,
    skill: Skill,
    demo: usize,
}

impl Case {
    fn new(task: &str, demo: usize) -> Case {
        let mut lowered = lowered(task);
        // The figures do not depend on the controller; the QP one needs the `qp` feature.
        lowered.program.controller.solver = Solver::Riccati;
        let skill = skill::train(&lowered.plan, &lowered.demonstrations, None).unwrap();
        Case {
            lowered,
            skill,
            demo,
        }
    }

    fn training(&self) -> Vec<&taskc_runtime::observations::Demonstration> {
        self.lowered
            .plan
            .with_role(&self.lowered.demonstrations, Split::Train)
            .unwrap()
            .into_iter()
            .map(|(_, demo)| demo)
            .collect()
    }

    fn request(&self) -> Request<'_> {
        let demo = &self.lowered.demonstrations[&self.demo];
        Request {
            program: &self.lowered.program,
            training: self.training(),
            model: Some(&self.skill.model),
            compared: Vec::new(),
            given: Some(Given {
                label: format!("demonstration {}", self.demo),
                situation: situation_of(demo, 1),
                demonstration: Some(demo),
                horizon: demo.trajectory.ncols(),
            }),
            sweep: None,
            table: None,
            dims: taskc_plot::dims(&self.lowered.program.spec, None).unwrap(),
        }
    }

    fn k(&self) -> usize {
        self.skill.model.states()
    }
}

/// The document's elements named `tag` whose stroke is `role`'s grey and width.
fn strokes(document: &roxmltree::Document, tag: &str, role: Role) -> usize {
    let (_, width) = role.grey_and_width();
    let color = role.svg_color();
    document
        .descendants()
        .filter(|node| node.has_tag_name(tag))
        .filter(|node| node.attribute("stroke") == Some(color.as_str()))
        .filter(|node| node.attribute("stroke-width") == Some(width.to_string().as_str()))
        .count()
}

fn elements(document: &roxmltree::Document, tag: &str) -> usize {
    document
        .descendants()
        .filter(|node| node.has_tag_name(tag))
        .count()
}

fn texts(document: &roxmltree::Document, text: &str) -> usize {
    document
        .descendants()
        .filter(|node| node.has_tag_name("text") && node.text().map(str::trim) == Some(text))
        .count()
}

/// Renders the SVG and returns the share of pixels that are not white.
fn ink(svg: &str) -> f64 {
    let tree = resvg::usvg::Tree::from_str(svg, &resvg::usvg::Options::default()).unwrap();
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let pixels = pixmap.pixels();
    let inked = pixels
        .iter()
        .filter(|p| p.alpha() > 0 && (p.red() < 250 || p.green() < 250 || p.blue() < 250))
        .count();
    inked as f64 / pixels.len() as f64
}

/// Checks one figure: XML, rendered ink, and the element counts of `expect`.
fn check(figure: &Figure, expect: impl Fn(&roxmltree::Document)) {
    let document = roxmltree::Document::parse(&figure.svg)
        .unwrap_or_else(|error| panic!("{}: not XML: {error}", figure.kind.name()));
    let ink = ink(&figure.svg);
    assert!(ink > 0.01, "{}: blank ({ink})", figure.kind.name());
    expect(&document);
}

fn figure(figures: &[Figure], kind: Kind) -> &Figure {
    figures.iter().find(|f| f.kind == kind).unwrap()
}

/// The counts every task shares: the contours and demonstrations in each frame and
/// adapted, the curves of the reproduction, the bands of the forward variable.
fn check_common(case: &Case, figures: &[Figure]) {
    let k = case.k();
    let demos = case.training().len();
    let frames = case.lowered.program.spec.frames.len();
    check(figure(figures, Kind::Frames), |svg| {
        // One contour of each kind per component and frame, and one legend line each.
        assert_eq!(strokes(svg, "polyline", Role::OneSigma), frames * (k + 1));
        assert_eq!(strokes(svg, "polyline", Role::TwoSigma), frames * (k + 1));
        assert_eq!(
            strokes(svg, "polyline", Role::Demonstration),
            frames * (demos + 1)
        );
        assert_eq!(texts(svg, "1 sigma"), frames);
        assert!(texts(svg, &k.to_string()) >= frames);
    });
    check(figure(figures, Kind::Model), |svg| {
        assert_eq!(strokes(svg, "polyline", Role::OneSigma), k + 1);
        assert_eq!(strokes(svg, "polyline", Role::TwoSigma), k + 1);
        assert_eq!(strokes(svg, "polyline", Role::Demonstration), demos + 1);
        assert_eq!(texts(svg, "demonstrations"), 1);
    });
    check(figure(figures, Kind::States), |svg| {
        assert_eq!(elements(svg, "polygon"), k);
        assert_eq!(strokes(svg, "polyline", Role::Plan), 1);
    });
    check(figure(figures, Kind::Correlation), |svg| {
        // The white ground, K x K cells per frame, and the grey scale.
        assert_eq!(
            elements(svg, "rect"),
            1 + frames * k * k + taskc_plot::figures::correlation::SCALE_CELLS
        );
    });
}

/// `against_time` panels of the reproduction (every plotted coordinate, at most nine, and
/// one per quaternion block), then the 2-D view; each curve once per panel, and once in
/// the legend.
fn check_reproduction(case: &Case, figures: &[Figure], against_time: usize) {
    let demos = case.training().len();
    let panels = against_time + 1;
    check(figure(figures, Kind::Reproduction), |svg| {
        assert_eq!(strokes(svg, "polyline", Role::Reproduction), panels + 1);
        assert_eq!(strokes(svg, "polyline", Role::Target), panels + 1);
        assert_eq!(
            strokes(svg, "polyline", Role::Demonstration),
            panels * demos + 1
        );
        assert_eq!(texts(svg, "reproduction"), 1);
    });
}

fn check_durations(case: &Case, figures: &[Figure]) {
    let k = case.k();
    check(figure(figures, Kind::Durations), |svg| {
        // The chain's outlined circles, and one curve per state besides its arrows.
        assert_eq!(strokes(svg, "circle", Role::Plan), k);
        assert!(strokes(svg, "polyline", Role::Plan) >= k);
        assert_eq!(texts(svg, &format!("state {k}")), 1);
    });
}

#[test]
fn every_figure_of_the_valve_task() {
    let case = Case::new("tasks/valve.task", 5);
    let request = case.request();
    assert_eq!(
        request.applicable(),
        [
            Kind::Frames,
            Kind::Model,
            Kind::Reproduction,
            Kind::States,
            Kind::Durations,
            Kind::Correlation
        ]
    );
    let figures = request.draw(&request.applicable()).unwrap();
    check_common(&case, &figures);
    // x, y, z; the orientation's angle; the plane.
    check_reproduction(&case, &figures, 4);
    check_durations(&case, &figures);
    check(figure(&figures, Kind::Model), |svg| {
        // Two axes for each of the two frames.
        assert_eq!(strokes(svg, "polyline", Role::Axis), 4);
    });
}

#[test]
fn every_figure_of_the_two_dimensional_task_with_affine_frames() {
    let case = Case::new("tasks/tp_affine.task", 1);
    let request = case.request();
    let figures = request.draw(&request.applicable()).unwrap();
    check_common(&case, &figures);
    check_reproduction(&case, &figures, 2);
    check_durations(&case, &figures);
}

#[test]
fn every_figure_of_the_joint_space_task() {
    let case = Case::new("tasks/valve_joints.task", 2);
    let request = case.request();
    let figures = request.draw(&request.applicable()).unwrap();
    check_common(&case, &figures);
    // Seven joints against time, and the plane of the first two.
    check_reproduction(&case, &figures, 7);
    check_durations(&case, &figures);
}

#[test]
fn a_mixture_has_no_durations_and_says_so() {
    let case = Case::new("tasks/tp_gmr.task", 1);
    let request = case.request();
    assert!(!request.applicable().contains(&Kind::Durations));
    let error = request.draw(&[Kind::Durations]).unwrap_err().to_string();
    assert!(
        error.contains("`durations`") && error.contains("temporal = none"),
        "{error}"
    );
    let figures = request.draw(&request.applicable()).unwrap();
    check_common(&case, &figures);
}

#[test]
fn the_sweep_and_the_table_figures() {
    let case = Case::new("tasks/valve.task", 5);
    let points: Vec<SweepPoint> = [(2, 0.0), (4, 0.0), (2, 1.0), (4, 1.0), (6, 1.0)]
        .into_iter()
        .map(|(k, alpha)| SweepPoint {
            k,
            alpha,
            train_mse: 1.0 / k as f64,
            test_mse: Some(2.0 / k as f64),
            cov_params: k * 100,
        })
        .collect();
    let rows = [0.0, 0.5, 1.0].map(|alpha| TableRow {
        alpha,
        train_mse: 0.002 + alpha * 0.001,
        test_mse: 0.005,
    });
    let paper: Vec<TableRow> = taskc_eval::table::paper_table("valve")
        .iter()
        .map(|p| TableRow {
            alpha: p.alpha,
            train_mse: p.train_mse,
            test_mse: p.test_mse,
        })
        .collect();
    let mut request = case.request();
    request.sweep = Some(&points);
    request.table = Some((&rows, &paper));
    let figures = request.draw(&[Kind::Sweep, Kind::Table]).unwrap();
    check(figure(&figures, Kind::Sweep), |svg| {
        // Per alpha: train, test and parameters, each a curve and a legend line.
        for n in 0..2 {
            assert_eq!(strokes(svg, "polyline", Role::Series(n)), 6);
        }
        assert_eq!(texts(svg, "test, alpha = 1"), 1);
    });
    check(figure(&figures, Kind::Table), |svg| {
        for n in 0..4 {
            assert_eq!(strokes(svg, "polyline", Role::Series(n)), 2, "series {n}");
        }
        assert_eq!(texts(svg, "paper test"), 1);
    });
}

/// Two models' correlations side by side, one map per model and frame.
#[test]
fn correlations_of_two_models_side_by_side() {
    let case = Case::new("tasks/valve.task", 5);
    let full = skill::train(&case.lowered.plan, &case.lowered.demonstrations, Some(0.0)).unwrap();
    let mut request = case.request();
    request.compared = vec![
        ("alpha = 0".to_string(), &full.model),
        ("alpha = 1".to_string(), &case.skill.model),
    ];
    let figures = request.draw(&[Kind::Correlation]).unwrap();
    let k = case.k();
    check(&figures[0], |svg| {
        assert_eq!(
            elements(svg, "rect"),
            1 + 2 * 2 * k * k + taskc_plot::figures::correlation::SCALE_CELLS
        );
    });
}

/// `--what` a figure the request cannot draw, or a coordinate the layout lacks: errors
/// that say what to give.
#[test]
fn requests_that_cannot_apply_are_errors() {
    let case = Case::new("tasks/valve.task", 5);
    let request = case.request();
    let error = request.draw(&[Kind::Sweep]).unwrap_err().to_string();
    assert!(error.contains("--sweep FILE"), "{error}");
    let mut request = case.request();
    request.given = None;
    let error = request.draw(&[Kind::States]).unwrap_err().to_string();
    assert!(error.contains("--demo N"), "{error}");
    let names = ["x".to_string(), "nope".to_string()];
    let error = taskc_plot::dims(&case.lowered.program.spec, Some(&names))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("`nope`") && error.contains("x, y, z"),
        "{error}"
    );
}
