//! The time-driven route of PbDlib's TP-GMM: a mixture over time and a planar position
//! seen from two affine frames (`temporal = none`), reproduced by Gaussian mixture
//! regression on time after the product of Gaussians over the frames; and the HMM
//! temporal model beside the HSMM.

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};
use taskc_runtime::error::PlanError;
use taskc_runtime::frames::{Frame, FrameKind, FramePoses, Transform};
use taskc_runtime::gaussian::Gaussian;
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::observations::Observations;
use taskc_runtime::plan::*;
use taskc_runtime::skill::{Learned, RunError};
use taskc_runtime::{Demonstration, gmr, pog, skill};

const STEPS: usize = 80;
const DT: f64 = 0.01;

fn layout() -> Layout {
    Layout::new(
        vec![
            Block {
                name: "time".into(),
                space: Space::Euclidean(1),
            },
            Block {
                name: "position".into(),
                space: Space::Euclidean(2),
            },
        ],
        0,
    )
    .unwrap()
}

fn spec(temporal: Temporal) -> TaskSpec {
    let frame = |name: &str| FramePlan {
        name: name.into(),
        kind: FrameKind::Affine,
        acts_on: vec!["position".into()],
        source: FrameSource::Columns {
            prefix: name.into(),
            varying: false,
        },
    };
    TaskSpec {
        version: FORMAT_VERSION,
        task: "tp".into(),
        dt: DT,
        layout: layout(),
        frames: vec![frame("start"), frame("goal")],
        columns: Columns {
            values: vec![vec![], vec!["x".into(), "y".into()]],
            rates: vec![None, None],
            clocks: vec!["time".into()],
        },
        inputs: vec!["time".into()],
        temporal,
    }
}

fn rotation(theta: f64) -> Matrix2<f64> {
    Matrix2::new(theta.cos(), -theta.sin(), theta.sin(), theta.cos())
}

/// An affine frame with a rotation scaled by `scale` at `p`.
fn frame(p: [f64; 2], theta: f64, scale: f64) -> Frame {
    let a = rotation(theta) * scale;
    Frame::with(
        Transform::affine(
            DMatrix::from_fn(2, 2, |r, c| a[(r, c)]),
            DVector::from_column_slice(&p),
        )
        .unwrap(),
        Some(vec![1]),
    )
}

/// From the start frame to the goal frame, with a bump along the start frame's y axis.
fn motion(start: Placement, goal: Placement, wobble: f64) -> DMatrix<f64> {
    let (ps, pg) = (Vector2::from(start.0), Vector2::from(goal.0));
    DMatrix::from_fn(3, STEPS, |row, t| {
        let s = t as f64 / (STEPS - 1) as f64;
        let blend = s * s * (3.0 - 2.0 * s);
        let bump = rotation(start.1) * Vector2::new(0.0, 0.25 * (std::f64::consts::PI * s).sin());
        let tremor = 0.002 * (7.0 * s + wobble).sin();
        let x = ps + (pg - ps) * blend + bump + Vector2::new(tremor, -tremor);
        match row {
            0 => t as f64 * DT,
            r => x[r - 1],
        }
    })
}

/// A frame's origin and angle.
type Placement = ([f64; 2], f64);

fn situations() -> Vec<(Placement, Placement)> {
    (0..4)
        .map(|i| {
            let a = i as f64;
            (
                ([0.1 * a, -0.1 * a], 0.4 * a - 0.6),
                ([1.0 - 0.05 * a, 0.3 + 0.1 * a], 0.3 - 0.2 * a),
            )
        })
        .collect()
}

fn train(temporal: Temporal) -> (skill::Skill, TrainingPlan, Demonstrations) {
    let mut demonstrations = Demonstrations::new();
    let mut files = Vec::new();
    for (i, (start, goal)) in situations().into_iter().enumerate() {
        let number = i + 1;
        demonstrations.insert(
            number,
            Demonstration {
                trajectory: motion(start, goal, i as f64),
                frames: vec![
                    FramePoses::Constant(frame(start.0, start.1, 0.5)),
                    FramePoses::Constant(frame(goal.0, goal.1, 2.0)),
                ],
            },
        );
        files.push(DemoFile {
            number,
            path: format!("demo_{number}.csv").into(),
            role: Role::Train,
            rows: STEPS,
        });
    }
    let mut model = ModelPlan::new(4);
    model.em.max_iter = 40;
    let plan = TrainingPlan {
        spec: spec(temporal),
        demonstrations: files,
        model,
    };
    let trained = skill::train(&plan, &demonstrations, None).unwrap();
    (trained, plan, demonstrations)
}

fn program(temporal: Temporal, reproduce: Reproduce) -> Program {
    let mut controller = ControllerPlan::new(3, STEPS);
    controller.reproduce = reproduce;
    controller.control_weight = vec![1e-4; 3];
    Program {
        spec: spec(temporal),
        controller,
        scene: None,
    }
}

#[test]
fn without_a_temporal_model_the_mixture_is_kept_with_the_likelihood_training_reports() {
    let (trained, plan, demonstrations) = train(Temporal::None);
    let Learned::Mixture(mixture) = &trained.model else {
        panic!("temporal = none keeps the mixture");
    };
    assert!(trained.hmm_report.is_none());
    let training: Vec<Demonstration> = demonstrations.values().cloned().collect();
    let data = Observations::from_demonstrations(&plan.spec.layout, &training).unwrap();
    let measured = mixture.log_likelihood(&data).unwrap() / data.points() as f64;
    let reported = *trained.mixture_report.log_likelihood.last().unwrap();
    assert!(
        (measured - reported).abs() < 1e-9,
        "{measured} against {reported}"
    );
}

#[test]
fn gmr_over_two_frames_is_gmr_on_the_product_of_gaussians_computed_by_hand() {
    let (trained, _, demonstrations) = train(Temporal::None);
    let demo = &demonstrations[&2];
    let situation = skill::situation_of(demo, 1);
    let program = program(Temporal::None, Reproduce::Gmr);
    let reproduced = skill::reproduce(&program, &trained.model, &situation, STEPS).unwrap();
    let mixture = trained.model.emissions();
    let layout = layout();
    let frames: Vec<Frame> = demo.frames.iter().map(|f| f.at(0).clone()).collect();
    // By hand: each component's Gaussians mapped by the frames and multiplied in the
    // precision form of Eq. 14, then the regression from scratch.
    let products: Vec<Gaussian> = (0..mixture.components())
        .map(|i| {
            let mapped: Vec<Gaussian> = (0..2)
                .map(|j| pog::transformed(mixture, &layout, i, j, &frames[j]))
                .collect();
            pog::product_by_precisions(&mapped).unwrap()
        })
        .collect();
    for t in [0, 17, 40, 79] {
        let x = DVector::from_element(1, t as f64 * DT);
        let expected = gmr::regress(&mixture.priors, &products, &[0], &[1, 2], &x).unwrap();
        for c in 0..2 {
            let got = reproduced.states[(1 + c, t)];
            assert!(
                (got - expected.mean[c]).abs() < 1e-9,
                "step {t}: {got} against {}",
                expected.mean[c]
            );
        }
        assert_eq!(
            reproduced.states[(0, t)],
            t as f64 * DT,
            "time is the input"
        );
    }
    // The regression follows the demonstration it was shown, over a reach of about a metre,
    // to within the few centimetres four components over a curved path allow (4.1 cm RMS
    // when this was written).
    let squares: f64 = (0..STEPS)
        .map(|t| {
            let dx = reproduced.states[(1, t)] - demo.trajectory[(1, t)];
            let dy = reproduced.states[(2, t)] - demo.trajectory[(2, t)];
            dx * dx + dy * dy
        })
        .sum();
    let rms = (squares / STEPS as f64).sqrt();
    assert!(
        rms < 0.05,
        "the regression strays {rms} from the demonstration"
    );
}

#[test]
fn gmr_lqt_tracks_the_regression_and_lqt_refuses_a_model_without_a_temporal_model() {
    let (trained, _, demonstrations) = train(Temporal::None);
    let demo = &demonstrations[&3];
    let situation = skill::situation_of(demo, 1);
    let regressed = skill::reproduce(
        &program(Temporal::None, Reproduce::Gmr),
        &trained.model,
        &situation,
        STEPS,
    )
    .unwrap();
    let tracked = skill::reproduce(
        &program(Temporal::None, Reproduce::GmrLqt),
        &trained.model,
        &situation,
        STEPS,
    )
    .unwrap();
    let end = |states: &DMatrix<f64>| Vector2::new(states[(1, STEPS - 1)], states[(2, STEPS - 1)]);
    let gap = (end(&regressed.states) - end(&tracked.states)).norm();
    assert!(gap < 0.02, "LQT ends {gap} from the regression's end");
    assert_eq!(
        tracked.gains.len(),
        STEPS - 1,
        "the Riccati gains of every step"
    );
    let error = program(Temporal::None, Reproduce::Lqt).check().unwrap_err();
    assert!(matches!(error, PlanError::NoTemporalModel), "{error}");
    // A model of another temporal model than the task's is refused.
    let error = skill::reproduce(
        &program(Temporal::Hsmm, Reproduce::Gmr),
        &trained.model,
        &situation,
        STEPS,
    )
    .unwrap_err();
    assert!(matches!(error, RunError::Temporal { .. }), "{error}");
    assert_eq!(taskc_runtime::error::Coded::code(&error), "E0415");
}

#[test]
fn the_hmm_and_the_hsmm_both_reproduce_the_reach_with_lqt() {
    for temporal in [Temporal::Hmm, Temporal::Hsmm] {
        let (trained, _, demonstrations) = train(temporal);
        assert_eq!(trained.model.temporal(), temporal);
        assert_eq!(trained.model.hsmm().is_some(), temporal == Temporal::Hsmm);
        let demo = &demonstrations[&1];
        let situation = skill::situation_of(demo, 1);
        let reproduced = skill::reproduce(
            &program(temporal, Reproduce::Lqt),
            &trained.model,
            &situation,
            STEPS,
        )
        .unwrap();
        // The planned states move forward through the left-right chain.
        assert!(reproduced.plan.states.windows(2).all(|w| w[1] >= w[0]));
        assert!(*reproduced.plan.states.last().unwrap() > 0);
        // Time is not controlled: it is the input's own value at every step.
        assert!((reproduced.states[(0, STEPS - 1)] - (STEPS - 1) as f64 * DT).abs() < 1e-12);
    }
}

/// The task of [`spec`] with one frame, `world`, acting on the position.
fn one_frame_spec() -> TaskSpec {
    let mut spec = spec(Temporal::None);
    spec.frames.truncate(1);
    spec.frames[0].name = "world".into();
    spec
}

#[test]
fn through_an_identity_frame_gmr_regresses_the_model_s_own_components() {
    // Trained and reproduced with one frame that is the identity, GMR takes the model's
    // components as they are (no product of Gaussians, no copy); with a frame that only
    // nearly is, the general route. Both against the regression from scratch.
    let identity = || frame([0.0, 0.0], 0.0, 1.0);
    let mut demonstrations = Demonstrations::new();
    let mut files = Vec::new();
    for (i, (start, goal)) in situations().into_iter().enumerate() {
        demonstrations.insert(
            i + 1,
            Demonstration {
                trajectory: motion(start, goal, i as f64),
                frames: vec![FramePoses::Constant(identity())],
            },
        );
        files.push(DemoFile {
            number: i + 1,
            path: format!("demo_{}.csv", i + 1).into(),
            role: Role::Train,
            rows: STEPS,
        });
    }
    let mut model = ModelPlan::new(4);
    model.em.max_iter = 40;
    let plan = TrainingPlan {
        spec: one_frame_spec(),
        demonstrations: files,
        model,
    };
    let trained = skill::train(&plan, &demonstrations, None).unwrap();
    let mut program = program(Temporal::None, Reproduce::Gmr);
    program.spec = one_frame_spec();
    let layout = layout();
    assert!(identity().is_identity(&layout));
    let shifted = frame([1e-3, 0.0], 0.0, 1.0);
    assert!(!shifted.is_identity(&layout));
    assert!(!frame([0.0, 0.0], 1e-3, 1.0).is_identity(&layout));
    let mixture = trained.model.emissions();
    for (world, exact) in [(identity(), 1e-12), (shifted, 1e-9)] {
        let mut situation = skill::situation_of(&demonstrations[&1], 1);
        situation.frames = vec![FramePoses::Constant(world.clone())];
        let reproduced = skill::reproduce(&program, &trained.model, &situation, STEPS).unwrap();
        let seen: Vec<Gaussian> = (0..mixture.components())
            .map(|i| pog::transformed(mixture, &layout, i, 0, &world))
            .collect();
        for t in [0, 23, 79] {
            let x = DVector::from_element(1, t as f64 * DT);
            let expected = gmr::regress(&mixture.priors, &seen, &[0], &[1, 2], &x).unwrap();
            for c in 0..2 {
                let got = reproduced.states[(1 + c, t)];
                assert!(
                    (got - expected.mean[c]).abs() < exact,
                    "step {t}: {got} against {}",
                    expected.mean[c]
                );
            }
        }
    }
}
