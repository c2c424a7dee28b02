//! How each thing drawn looks. Roles differ in grey level and line width at once, so a
//! figure reads in grey-scale print; the tests count a role's elements by the two.

use plotters::style::{RGBColor, ShapeStyle};

/// What a line or marker stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The training demonstrations: thin, light.
    Demonstration,
    /// The demonstration of the situation reproduced, when there is one.
    Target,
    /// The reproduction: thick, black.
    Reproduction,
    /// A component's one-standard-deviation contour.
    OneSigma,
    /// A component's two-standard-deviation contour: thinner and lighter.
    TwoSigma,
    /// A frame's axes.
    Axis,
    /// The planned state over time, and each state's duration distribution.
    Plan,
    /// The n-th series of a comparison (alpha, or taskc against the paper): cycles through
    /// four greys; markers (circle, triangle, square, cross) tell series apart as well.
    Series(usize),
}

impl Role {
    /// Grey level (0 black, 255 white) and stroke width in pixels.
    pub fn grey_and_width(self) -> (u8, u32) {
        match self {
            Role::Demonstration => (175, 1),
            Role::Target => (95, 2),
            Role::Reproduction => (0, 3),
            Role::OneSigma => (40, 2),
            Role::TwoSigma => (120, 1),
            Role::Axis => (60, 3),
            Role::Plan => (20, 2),
            Role::Series(n) => ([0, 100, 160, 50][n % SERIES], 2),
        }
    }

    pub fn color(self) -> RGBColor {
        let (grey, _) = self.grey_and_width();
        RGBColor(grey, grey, grey)
    }

    pub fn style(self) -> ShapeStyle {
        let (_, width) = self.grey_and_width();
        ShapeStyle::from(self.color()).stroke_width(width)
    }

    /// The colour as the SVG writes it (`#AFAFAF`), for counting elements.
    pub fn svg_color(self) -> String {
        let (grey, _) = self.grey_and_width();
        format!("#{grey:02X}{grey:02X}{grey:02X}")
    }
}

/// Distinct series styles before they repeat.
pub const SERIES: usize = 4;

/// The fill of the i-th state's band in a stacked area: three greys in turn, so that
/// neighbours always differ.
pub fn band(i: usize) -> RGBColor {
    let grey = [90, 160, 215][i % 3];
    RGBColor(grey, grey, grey)
}

/// The grey of a value in [-1, 1] in a heat map: black at 1, white at -1.
pub fn heat(value: f64) -> RGBColor {
    if !value.is_finite() {
        return RGBColor(255, 255, 255);
    }
    let grey = ((1.0 - value.clamp(-1.0, 1.0)) / 2.0 * 255.0).round() as u8;
    RGBColor(grey, grey, grey)
}

/// The font of every label.
pub const FONT: &str = "sans-serif";
