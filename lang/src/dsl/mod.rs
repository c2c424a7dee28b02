//! The `.task` surface syntax.

pub mod lexer;
pub mod parser;
