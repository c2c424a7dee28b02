//! What `taskc plot` asks for, and which figures apply to it: the figures drawn from one
//! task, its model and one situation, reproduced once for all of them.

use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::Program;
use taskc_runtime::pog;
use taskc_runtime::skill::{self, Learned, Reproduction};

use crate::PlotError;
use crate::figures::sweep::SweepPoint;
use crate::figures::table::TableRow;
use crate::figures::{self, Figure, Kind, Scene, Situation};

/// A situation to reproduce: its name in captions (`demonstration 2`), the runtime's
/// situation, its demonstration if it is one, and the steps to reproduce.
pub struct Given<'a> {
    pub label: String,
    pub situation: skill::Situation,
    pub demonstration: Option<&'a Demonstration>,
    pub horizon: usize,
}

/// Everything the figures may draw from; what is `None` leaves out the figures needing it.
pub struct Request<'a> {
    pub program: &'a Program,
    pub training: Vec<&'a Demonstration>,
    pub model: Option<&'a Learned>,
    /// Models whose correlation is drawn side by side (labelled, e.g. by alpha); empty:
    /// the model's alone.
    pub compared: Vec<(String, &'a Learned)>,
    pub given: Option<Given<'a>>,
    pub sweep: Option<&'a [SweepPoint]>,
    /// taskc's rows and the paper's.
    pub table: Option<(&'a [TableRow], &'a [TableRow])>,
    pub dims: [usize; 2],
}

impl Request<'_> {
    /// The figures that apply: those of a model when there is one (`durations` only with a
    /// temporal model, those of a situation only with one), `sweep` and `table` when their
    /// rows are given.
    pub fn applicable(&self) -> Vec<Kind> {
        Kind::ALL
            .into_iter()
            .filter(|&kind| self.why_not(kind).is_none())
            .collect()
    }

    /// Why `kind` cannot be drawn for this request, if it cannot.
    pub fn why_not(&self, kind: Kind) -> Option<String> {
        let model = || {
            self.model.is_none().then(|| "it needs a trained model (--model MODEL, or train the task first: `taskc train TASK`)".to_string())
        };
        match kind {
            Kind::Frames | Kind::Correlation => model(),
            Kind::Model | Kind::Reproduction | Kind::States => model().or_else(|| {
                self.given
                    .is_none()
                    .then(|| "it needs a situation: --demo N or --frames FILE".to_string())
            }),
            Kind::Durations => model().or_else(|| {
                matches!(self.model, Some(Learned::Mixture(_))).then(|| {
                    "the task has `temporal = none`: a mixture has no states in sequence and no durations (use `temporal = hsmm` or `hmm`)".to_string()
                })
            }),
            Kind::Sweep => self
                .sweep
                .is_none()
                .then(|| "it needs a sweep's rows: --sweep FILE (the JSON of `taskc sweep --format json`)".to_string()),
            Kind::Table => self
                .table
                .is_none()
                .then(|| "it needs Table I's rows: --eval FILE (the JSON of `taskc eval --format json`)".to_string()),
        }
    }

    /// Draws `kinds`, in the order given; the first that cannot be drawn is the error.
    pub fn draw(&self, kinds: &[Kind]) -> Result<Vec<Figure>, PlotError> {
        for &kind in kinds {
            if let Some(why) = self.why_not(kind) {
                return Err(PlotError::NotApplicable {
                    figure: kind.name(),
                    why,
                });
            }
        }
        let needs_reproduction = kinds
            .iter()
            .any(|k| matches!(k, Kind::Model | Kind::Reproduction | Kind::States));
        let reproduction = match (&self.given, self.model) {
            (Some(given), Some(model)) if needs_reproduction => Some(skill::reproduce(
                self.program,
                model,
                &given.situation,
                given.horizon,
            )?),
            _ => None,
        };
        let scene = Scene {
            spec: &self.program.spec,
            training: self.training.clone(),
            dims: self.dims,
        };
        kinds
            .iter()
            .map(|&kind| {
                let svg = self.one(kind, &scene, reproduction.as_ref())?;
                Ok(Figure { kind, svg })
            })
            .collect()
    }

    fn one(
        &self,
        kind: Kind,
        scene: &Scene,
        reproduction: Option<&Reproduction>,
    ) -> Result<String, PlotError> {
        let unavailable = || PlotError::NotApplicable {
            figure: kind.name(),
            why: self.why_not(kind).unwrap_or_default(),
        };
        let model = self.model.ok_or_else(unavailable);
        let situation = || -> Result<Situation, PlotError> {
            let (Some(given), Some(reproduction)) = (&self.given, reproduction) else {
                return Err(unavailable());
            };
            Ok(self.situation(given, reproduction))
        };
        match kind {
            Kind::Frames => figures::frames::draw(scene, model?.emissions()),
            Kind::Model => {
                let situation = situation()?;
                let frames: Vec<_> = situation.frames.iter().map(|(_, f)| f.clone()).collect();
                let adapted = pog::adapt(model?.emissions(), &self.program.spec.layout, &frames)
                    .map_err(|error| PlotError::Empty {
                        figure: "model",
                        why: error.to_string(),
                    })?;
                figures::model::draw(scene, &situation, &adapted)
            }
            Kind::Reproduction => figures::reproduction::draw(scene, &situation()?),
            Kind::States => {
                let situation = situation()?;
                figures::states::draw(
                    &situation.reproduction.plan,
                    self.program.spec.dt,
                    &situation.label,
                )
            }
            Kind::Durations => figures::durations::draw(model?, self.program.spec.dt),
            Kind::Correlation => {
                let names: Vec<String> = self
                    .program
                    .spec
                    .frames
                    .iter()
                    .map(|f| f.name.clone())
                    .collect();
                let compared: Vec<(String, &taskc_runtime::gmm::TpGmm)> =
                    if self.compared.is_empty() {
                        let model = model?.emissions();
                        vec![(format!("alpha = {}", model.alpha), model)]
                    } else {
                        self.compared
                            .iter()
                            .map(|(label, m)| (label.clone(), m.emissions()))
                            .collect()
                    };
                figures::correlation::draw(&compared, &names)
            }
            Kind::Sweep => figures::sweep::draw(self.sweep.ok_or_else(unavailable)?),
            Kind::Table => {
                let (rows, paper) = self.table.ok_or_else(unavailable)?;
                figures::table::draw(rows, paper)
            }
        }
    }

    fn situation<'r>(&self, given: &Given<'r>, reproduction: &'r Reproduction) -> Situation<'r> {
        let frames = self
            .program
            .spec
            .frames
            .iter()
            .zip(&given.situation.frames)
            .map(|(plan, poses)| (plan.name.clone(), poses.at(0).clone()))
            .collect();
        Situation {
            label: given.label.clone(),
            frames,
            reproduction,
            demonstration: given.demonstration,
        }
    }
}
