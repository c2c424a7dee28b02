//! Constants and namespaces: what a name in a quantity position refers to.
//!
//! `let NAME = value` declares a constant of its file; `use "path" as NS` makes the
//! constants of another file visible as `NS.NAME`. Only one level of namespace is visible:
//! a used file's own namespaces stay private to it.

use std::rc::Rc;

use taskc_lang::{Span, Unit};

/// A quantity with its references resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    pub values: Vec<f64>,
    /// Written as a list (even of one item), as opposed to a single number.
    pub is_list: bool,
    pub unit: Option<Unit>,
    /// Where the value is written, or where the constant is referred to.
    pub span: Span,
    /// Where the unit is written, when the value is not a reference.
    pub unit_span: Option<Span>,
}

#[derive(Clone, Debug, Default)]
pub struct Scope {
    pub constants: Vec<(String, Quantity)>,
    pub namespaces: Vec<(String, Rc<Scope>)>,
}

/// What looking a name up found.
pub enum Lookup<'a> {
    Found(&'a Quantity),
    /// `ns.name` where `ns` is not a namespace.
    NoNamespace {
        namespace: &'a str,
    },
    /// A name that no constant of the scope (or the namespace) has.
    NoConstant {
        known: Vec<String>,
    },
}

impl Scope {
    pub fn constant(&self, name: &str) -> Option<&Quantity> {
        self.constants
            .iter()
            .find(|(candidate, _)| candidate == name)
            .map(|(_, quantity)| quantity)
    }

    pub fn lookup<'a>(&'a self, path: &'a str) -> Lookup<'a> {
        let Some((namespace, name)) = path.split_once('.') else {
            return match self.constant(path) {
                Some(quantity) => Lookup::Found(quantity),
                None => Lookup::NoConstant {
                    known: self.visible_names(),
                },
            };
        };
        let Some((_, scope)) = self
            .namespaces
            .iter()
            .find(|(candidate, _)| candidate == namespace)
        else {
            return Lookup::NoNamespace { namespace };
        };
        match scope.constant(name) {
            Some(quantity) => Lookup::Found(quantity),
            None => Lookup::NoConstant {
                known: scope
                    .constants
                    .iter()
                    .map(|(constant, _)| format!("{namespace}.{constant}"))
                    .collect(),
            },
        }
    }

    /// Every name a reference in this scope may use.
    pub fn visible_names(&self) -> Vec<String> {
        let own = self.constants.iter().map(|(name, _)| name.clone());
        let used = self.namespaces.iter().flat_map(|(namespace, scope)| {
            scope
                .constants
                .iter()
                .map(move |(name, _)| format!("{namespace}.{name}"))
        });
        own.chain(used).collect()
    }
}
