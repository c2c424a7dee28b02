//! Frames on planar tasks: `pose2` frames act on an `R2` block (the case that used to be
//! the identity in silence), affine frames equal pose frames when they are the same map, and
//! a scaled and reflected set of frames gives the same local model up to that map.

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use taskc_runtime::error::PlanError;
use taskc_runtime::frames::{Frame, FrameKind, FramePoses, Transform};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::plan::*;
use taskc_runtime::{Demonstration, Situation, skill};

/// Each demonstration moves for `MOVING` steps, then rests at the goal.
const MOVING: usize = 60;
const STEPS: usize = 75;
const DT: f64 = 0.05;

fn layout() -> Layout {
    Layout::new(
        vec![Block {
            name: "position".into(),
            space: Space::Euclidean(2),
        }],
        1,
    )
    .unwrap()
}

fn spec(kind: FrameKind) -> TaskSpec {
    let frame = |name: &str| FramePlan {
        name: name.into(),
        kind,
        acts_on: vec!["position".into()],
        source: FrameSource::Columns {
            prefix: name.into(),
            varying: false,
        },
    };
    TaskSpec {
        version: FORMAT_VERSION,
        task: "planar".into(),
        dt: DT,
        layout: layout(),
        frames: vec![frame("start"), frame("goal")],
        columns: Columns {
            values: vec![vec!["x".into(), "y".into()]],
            rates: vec![None],
            clocks: vec![],
        },
        inputs: vec![],
        temporal: taskc_runtime::plan::Temporal::Hsmm,
    }
}

fn rotation(theta: f64) -> Matrix2<f64> {
    Matrix2::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos())
}

/// A planar frame: a position and an angle.
#[derive(Clone, Copy)]
struct Planar {
    p: [f64; 2],
    theta: f64,
}

/// A reach from the start frame to the goal frame with a bump to the start frame's left,
/// arriving along the goal frame's x axis (a shape that only the two frames together
/// explain), then a rest at the goal.
fn motion(start: Planar, goal: Planar) -> DMatrix<f64> {
    let (ps, pg) = (Vector2::from(start.p), Vector2::from(goal.p));
    let mut values = DMatrix::zeros(4, STEPS);
    for t in 0..STEPS {
        let s = (t as f64 / (MOVING - 1) as f64).min(1.0);
        let blend = s * s * (3.0 - 2.0 * s);
        let bump =
            rotation(start.theta) * Vector2::new(0.0, 0.3 * (std::f64::consts::PI * s).sin());
        let approach = rotation(goal.theta) * Vector2::new(-0.2 * (1.0 - blend), 0.0);
        // A hand's tremor of a few millimetres, so that no component is degenerate.
        let tremor = Vector2::new(
            (0.9 * t as f64 + ps[0]).sin(),
            (1.3 * t as f64 + pg[1]).cos(),
        ) * 0.003;
        let x = ps + (pg - ps) * blend + bump * (1.0 - blend) + approach * blend + tremor;
        values[(0, t)] = x[0];
        values[(1, t)] = x[1];
    }
    for c in 0..2 {
        let series: Vec<f64> = (0..STEPS).map(|t| values[(c, t)]).collect();
        for (t, rate) in taskc_runtime::data::differentiate(&series, DT)
            .into_iter()
            .enumerate()
        {
            values[(2 + c, t)] = rate;
        }
    }
    values
}

fn situations() -> Vec<(Planar, Planar)> {
    (0..5)
        .map(|i| {
            let a = i as f64;
            (
                Planar {
                    p: [0.1 * a, -0.05 * a],
                    theta: 0.3 * a - 0.4,
                },
                Planar {
                    p: [1.0 + 0.05 * a, 0.4 - 0.1 * a],
                    theta: -0.2 * a + 0.3,
                },
            )
        })
        .collect()
}

/// A frame of `kind` for a planar pose, mapped further by `extra` (local coordinates
/// `extra^-1 A^-1 (x - b)`): `pose2` and `affine` with `A = R`, `b = p` are the same map.
fn frame(kind: FrameKind, pose: Planar, extra: Matrix2<f64>) -> Frame {
    let transform = match kind {
        FrameKind::Pose2 => Transform::pose2(pose.p, pose.theta).unwrap(),
        _ => {
            let a = rotation(pose.theta) * extra;
            Transform::affine(
                DMatrix::from_fn(2, 2, |r, c| a[(r, c)]),
                DVector::from_column_slice(&pose.p),
            )
            .unwrap()
        }
    };
    Frame::with(transform, Some(vec![0]))
}

fn train(kind: FrameKind, extra: Matrix2<f64>) -> (skill::Skill, TrainingPlan) {
    let mut demonstrations = Demonstrations::new();
    let mut files = Vec::new();
    for (i, (start, goal)) in situations().into_iter().enumerate() {
        let number = i + 1;
        let frames = vec![
            FramePoses::Constant(frame(kind, start, extra)),
            FramePoses::Constant(frame(kind, goal, extra)),
        ];
        demonstrations.insert(
            number,
            Demonstration {
                trajectory: motion(start, goal),
                frames,
            },
        );
        files.push(DemoFile {
            number,
            path: format!("demo_{number}.csv").into(),
            role: Role::Train,
            rows: STEPS,
        });
    }
    let mut model = ModelPlan::new(5);
    model.em.init = Init::KBins;
    model.em.alpha = 0.0;
    model.em.cov_reg = 0.0;
    model.em.max_iter = 30;
    let plan = TrainingPlan {
        spec: spec(kind),
        demonstrations: files,
        model,
    };
    let trained = skill::train(&plan, &demonstrations, None).unwrap();
    (trained, plan)
}

#[test]
fn planar_frames_see_different_data_and_reproductions_follow_a_moved_goal() {
    let (trained, plan) = train(FrameKind::Pose2, Matrix2::identity());
    let model = trained.model.emissions();
    // Every demonstration ends at its goal, so the last component sits at the goal frame's
    // origin there, and far from the start frame's.
    let last = model.components() - 1;
    let in_goal = model.frames[1].means[last].rows(0, 2).norm();
    let in_start = model.frames[0].means[last].rows(0, 2).norm();
    assert!(in_goal < 0.05, "the goal frame sees the end at {in_goal}");
    assert!(in_start > 0.5, "the start frame sees the end at {in_start}");
    assert_ne!(model.frames[0].means[0], model.frames[1].means[0]);

    // A new situation between the demonstrated ones: the reproduction ends at the new goal.
    let start = Planar {
        p: [0.15, -0.1],
        theta: -0.1,
    };
    let goal = Planar {
        p: [1.08, 0.2],
        theta: 0.05,
    };
    // A control weight for this scale of motion (decimetres in a few seconds); the
    // default of 9 is the valve's, for metres at 10 Hz.
    let mut controller = ControllerPlan::new(2, 90);
    controller.control_weight = vec![0.01; 2];
    let program = Program {
        spec: plan.spec.clone(),
        controller,
        scene: None,
    };
    let mut first = motion(start, goal).column(0).into_owned();
    first.rows_mut(2, 2).fill(0.0);
    let situation = Situation {
        frames: vec![
            FramePoses::Constant(frame(FrameKind::Pose2, start, Matrix2::identity())),
            FramePoses::Constant(frame(FrameKind::Pose2, goal, Matrix2::identity())),
        ],
        observed: vec![first],
    };
    let reproduced = skill::reproduce(&program, &trained.model, &situation, 90).unwrap();
    let end = Vector2::new(reproduced.states[(0, 89)], reproduced.states[(1, 89)]);
    let miss = (end - Vector2::from(goal.p)).norm();
    // The goals of the demonstrations spread over 0.45 m; the reproduction ends within a
    // tenth of that.
    assert!(
        miss < 0.045,
        "the reproduction ends {miss} m from the moved goal"
    );
}

#[test]
fn an_affine_frame_that_is_the_pose2_map_gives_the_same_model() {
    let (planar, _) = train(FrameKind::Pose2, Matrix2::identity());
    let (affine, _) = train(FrameKind::Affine, Matrix2::identity());
    let a = planar.mixture_report.log_likelihood.last().unwrap();
    let b = affine.mixture_report.log_likelihood.last().unwrap();
    assert!((a - b).abs() < 1e-9, "{a} against {b}");
    for (x, y) in planar.model.emissions().frames[1]
        .means
        .iter()
        .zip(&affine.model.emissions().frames[1].means)
    {
        assert!((x - y).norm() < 1e-9);
    }
}

#[test]
fn scaled_and_reflected_frames_give_the_same_model_up_to_the_map() {
    // Every frame's A gains a scale of 2 along x and a reflection with scale 0.5 along y,
    // so that the data seen from each is S^-1 times the data seen before, rates included.
    let s = Matrix2::new(2.0, 0.0, 0.0, -0.5);
    let (plain, _) = train(FrameKind::Affine, Matrix2::identity());
    let (mapped, _) = train(FrameKind::Affine, s);
    // The log-density of S^-1 x is that of x plus ln |det S| per mapped coordinate pair:
    // two pairs (values and rates) in each of the two frames.
    let correction = 2.0 * 2.0 * s.determinant().abs().ln();
    let a = plain.mixture_report.log_likelihood.last().unwrap();
    let b = mapped.mixture_report.log_likelihood.last().unwrap();
    assert!(
        (a + correction - b).abs() < 1e-9,
        "{a} + {correction} against {b}"
    );
    let inverse = s.try_inverse().unwrap();
    for j in 0..2 {
        let before = &plain.model.emissions().frames[j];
        let after = &mapped.model.emissions().frames[j];
        for (x, y) in before.means.iter().zip(&after.means) {
            let expected = Vector2::from(inverse * Vector2::new(x[0], x[1]));
            assert!((expected - Vector2::new(y[0], y[1])).norm() < 1e-9);
        }
    }
}

#[test]
fn a_pose2_frame_matches_its_dense_a_and_b() {
    let layout = layout();
    let frame = frame(
        FrameKind::Pose2,
        Planar {
            p: [0.3, -0.7],
            theta: 1.1,
        },
        Matrix2::identity(),
    );
    let a = frame.a_matrix(&layout);
    let b = frame.b_vector(&layout);
    assert_eq!(b.as_slice(), [0.3, -0.7, 0.0, 0.0], "rates get no offset");
    let x = [0.4, 0.1, -2.0, 0.5];
    let mut local = [0.0; 4];
    frame.to_local(&layout, &x, &mut local);
    let dense = a.lu().solve(&(DVector::from_column_slice(&x) - b)).unwrap();
    for i in 0..4 {
        assert!((local[i] - dense[i]).abs() < 1e-12);
    }
}

#[test]
fn a_plan_whose_frame_cannot_act_on_its_blocks_is_refused() {
    let mut wrong = spec(FrameKind::Pose);
    let error = wrong.check().unwrap_err();
    assert!(
        matches!(
            &error,
            PlanError::Frame {
                error: taskc_runtime::frames::FrameError::CannotActOn { .. },
                ..
            }
        ),
        "{error}"
    );
    assert_eq!(taskc_runtime::error::Coded::code(&error), "E0302");
    // Without `acts_on`, a pose frame in a planar task acts on nothing: refused too.
    for frame in &mut wrong.frames {
        frame.acts_on.clear();
    }
    let error = wrong.check().unwrap_err();
    assert!(error.to_string().contains("acts on no block"), "{error}");
    assert!(spec(FrameKind::Pose2).check().is_ok());
    assert!(spec(FrameKind::Affine).check().is_ok());
}
