//! The state layout: which coordinates a datapoint has and what they are.
//!
//! A datapoint is `xi = [x; dx]` (Sec. IV-B): the blocks' values in layout order, then, when
//! the layout has first derivatives, the same blocks' rates in the same order. The valve task
//! (position R3, orientation quat, first derivatives) has D = (3 + 4) x 2 = 14.

use serde::{Deserialize, Serialize};

use thiserror::Error;

use crate::caps::MAX_DIM;

#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum LayoutError {
    #[error("a state layout needs at least one block")]
    NoBlocks,
    #[error("the derivative order must be 0 or 1, not {0}")]
    DerivativeOrder(usize),
    #[error("block `{0}` has no coordinates")]
    EmptyBlock(String),
    #[error("block `{0}` appears twice in the layout")]
    DuplicateBlock(String),
    #[error("the layout has more than {} coordinates", crate::caps::MAX_DIM)]
    TooLarge,
}

/// Written `"R3"` or `"quat"` in plans and model files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Space {
    /// `Rn`: n Euclidean coordinates.
    Euclidean(usize),
    /// A unit quaternion, stored as (w, x, y, z).
    Quaternion,
}

impl From<Space> for String {
    fn from(space: Space) -> String {
        match space {
            Space::Euclidean(n) => format!("R{n}"),
            Space::Quaternion => "quat".to_string(),
        }
    }
}

impl TryFrom<String> for Space {
    type Error = String;

    fn try_from(text: String) -> Result<Space, String> {
        if text == "quat" {
            return Ok(Space::Quaternion);
        }
        text.strip_prefix('R')
            .and_then(|digits| digits.parse::<usize>().ok())
            .filter(|&n| n > 0 && n <= MAX_DIM)
            .map(Space::Euclidean)
            .ok_or_else(|| format!("`{text}` is not a space (R1, R2, ... or quat)"))
    }
}

impl Space {
    pub fn dim(self) -> usize {
        match self {
            Space::Euclidean(n) => n,
            Space::Quaternion => 4,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Block {
    pub name: String,
    pub space: Space,
}

/// Blocks in order plus the derivative order (0 or 1).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "LayoutData")]
pub struct Layout {
    blocks: Vec<Block>,
    derivatives: usize,
}

/// A layout as read from a file, before it is checked.
#[derive(Deserialize)]
struct LayoutData {
    blocks: Vec<Block>,
    derivatives: usize,
}

impl TryFrom<LayoutData> for Layout {
    type Error = LayoutError;

    fn try_from(data: LayoutData) -> Result<Layout, LayoutError> {
        Layout::new(data.blocks, data.derivatives)
    }
}

/// Where one block, or its derivative, sits in a datapoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    pub block: usize,
    pub space: Space,
    /// 0 for the value, 1 for the first derivative.
    pub order: usize,
    pub offset: usize,
}

impl Layout {
    /// A layout of at least one block, with distinct names and a derivative order of 0 or 1.
    pub fn new(blocks: Vec<Block>, derivatives: usize) -> Result<Layout, LayoutError> {
        if blocks.is_empty() {
            return Err(LayoutError::NoBlocks);
        }
        if derivatives > 1 {
            return Err(LayoutError::DerivativeOrder(derivatives));
        }
        for (index, block) in blocks.iter().enumerate() {
            if block.space.dim() == 0 {
                return Err(LayoutError::EmptyBlock(block.name.clone()));
            }
            if blocks[..index]
                .iter()
                .any(|earlier| earlier.name == block.name)
            {
                return Err(LayoutError::DuplicateBlock(block.name.clone()));
            }
        }
        let values: usize = blocks.iter().map(|block| block.space.dim()).sum();
        if values.saturating_mul(derivatives + 1) > MAX_DIM {
            return Err(LayoutError::TooLarge);
        }
        Ok(Layout {
            blocks,
            derivatives,
        })
    }

    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    pub fn derivatives(&self) -> usize {
        self.derivatives
    }

    /// Coordinates of the values alone: the sum of the block sizes.
    pub fn value_dim(&self) -> usize {
        self.blocks.iter().map(|block| block.space.dim()).sum()
    }

    /// D, the size of a datapoint.
    pub fn dim(&self) -> usize {
        self.value_dim() * (self.derivatives + 1)
    }

    /// Every block and derivative with its offset, values first.
    pub fn segments(&self) -> Vec<Segment> {
        let value_dim = self.value_dim();
        let mut segments = Vec::with_capacity(self.blocks.len() * (self.derivatives + 1));
        for order in 0..=self.derivatives {
            let mut offset = order * value_dim;
            for (block, entry) in self.blocks.iter().enumerate() {
                segments.push(Segment {
                    block,
                    space: entry.space,
                    order,
                    offset,
                });
                offset += entry.space.dim();
            }
        }
        segments
    }

    /// The quaternion blocks' value segments.
    pub fn quaternions(&self) -> impl Iterator<Item = Segment> + '_ {
        self.segments()
            .into_iter()
            .filter(|segment| segment.space == Space::Quaternion && segment.order == 0)
    }

    /// The offset of a block's derivative, if the layout has derivatives.
    pub fn rate_offset(&self, segment: Segment) -> Option<usize> {
        (self.derivatives > 0).then(|| segment.offset % self.value_dim() + self.value_dim())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn valve() -> Layout {
        Layout::new(
            vec![
                Block {
                    name: "position".into(),
                    space: Space::Euclidean(3),
                },
                Block {
                    name: "orientation".into(),
                    space: Space::Quaternion,
                },
            ],
            1,
        )
        .unwrap()
    }

    #[test]
    fn the_valve_layout_has_fourteen_coordinates_in_paper_order() {
        let layout = valve();
        assert_eq!(layout.dim(), 14);
        let offsets: Vec<(usize, usize, usize)> = layout
            .segments()
            .iter()
            .map(|s| (s.block, s.order, s.offset))
            .collect();
        assert_eq!(offsets, [(0, 0, 0), (1, 0, 3), (0, 1, 7), (1, 1, 10)]);
        let quaternion = layout.quaternions().next().unwrap();
        assert_eq!(layout.rate_offset(quaternion), Some(10));
    }

    #[test]
    fn invalid_layouts_are_refused() {
        assert_eq!(Layout::new(vec![], 1), Err(LayoutError::NoBlocks));
        let block = Block {
            name: "a".into(),
            space: Space::Euclidean(2),
        };
        assert_eq!(
            Layout::new(vec![block.clone(), block.clone()], 0),
            Err(LayoutError::DuplicateBlock("a".into()))
        );
        assert_eq!(
            Layout::new(vec![block], 2),
            Err(LayoutError::DerivativeOrder(2))
        );
    }
}
