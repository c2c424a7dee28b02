//! Time-driven reproduction by Gaussian mixture regression (issue target in parentheses):
//! a 200-step horizon of a model over time and a planar position (D = 3), K = 3
//! components seen from P = 2 affine frames, end to end through `skill::reproduce`: the
//! program's checks, the product of Gaussians over the frames, and the regression at every
//! step (<= 50 us).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use taskc_runtime::frames::{Frame, FrameKind, FramePoses, Transform};
use taskc_runtime::gmm::{FrameGaussians, TpGmm};
use taskc_runtime::layout::{Block, Layout, Space};
use taskc_runtime::plan::*;
use taskc_runtime::skill::{self, Learned, Situation};

fn spec() -> TaskSpec {
    let layout = Layout::new(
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
    .unwrap();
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
        task: "bench".into(),
        dt: 0.01,
        layout,
        frames: vec![frame("start"), frame("goal")],
        columns: Columns {
            values: vec![vec![], vec!["x".into(), "y".into()]],
            rates: vec![None, None],
            clocks: vec!["time".into()],
        },
        inputs: vec!["time".into()],
        temporal: Temporal::None,
    }
}

/// Three components along time, each frame seeing its own spread.
fn mixture() -> TpGmm {
    let frame = |scale: f64| FrameGaussians {
        means: (0..3)
            .map(|i| DVector::from_vec(vec![0.5 * i as f64 + 0.25, scale * i as f64, -scale]))
            .collect(),
        covariances: (0..3)
            .map(|i| {
                DMatrix::from_row_slice(
                    3,
                    3,
                    &[
                        0.02,
                        0.01,
                        0.0, //
                        0.01,
                        0.05 * scale,
                        0.001 * i as f64, //
                        0.0,
                        0.001 * i as f64,
                        0.04 * scale,
                    ],
                )
            })
            .collect(),
        semi_tied: None,
        spread: Vec::new(),
    };
    TpGmm {
        alpha: 0.0,
        priors: vec![1.0 / 3.0; 3],
        frames: vec![frame(1.0), frame(0.5)],
    }
}

fn affine(p: [f64; 2], a: [f64; 4]) -> FramePoses {
    FramePoses::Constant(Frame::with(
        Transform::affine(
            DMatrix::from_row_slice(2, 2, &a),
            DVector::from_column_slice(&p),
        )
        .unwrap(),
        Some(vec![1]),
    ))
}

fn bench(c: &mut Criterion) {
    let mut controller = ControllerPlan::new(3, 200);
    controller.reproduce = Reproduce::Gmr;
    let program = Program {
        spec: spec(),
        controller,
        scene: None,
    };
    let model = Learned::Mixture(mixture());
    let situation = Situation {
        frames: vec![
            affine([-0.8, -0.8], [0.32, 0.0, 0.0, 0.32]),
            affine([-0.4, 0.35], [0.12, -0.29, -0.29, -0.12]),
        ],
        observed: vec![DVector::zeros(3)],
    };
    skill::reproduce(&program, &model, &situation, 200).expect("the benchmark reproduces");
    c.bench_function("gmr_reproduce/t200_d3_k3_p2", |b| {
        b.iter(|| skill::reproduce(black_box(&program), &model, &situation, 200))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
