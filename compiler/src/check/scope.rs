//! Constants and namespaces: what a name in a quantity position refers to.
//!
//! `let NAME = value` declares a constant of its file; `use "path" as NS` makes the
//! constants of another file visible as `NS.NAME`. Only one level of namespace is visible:
//! a used file's own namespaces stay private to it.

use std::collections::HashMap;
use std::rc::Rc;

use taskc_lang::{Span, Unit};

/// A quantity with its references resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// Shared, so that a chain of constants naming each other does not copy a long list
    /// once per link.
    pub values: Rc<[f64]>,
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
    constants: Vec<(String, Quantity)>,
    /// Where each constant is in `constants`, so that a lookup does not scan them all.
    index: HashMap<String, usize>,
    pub namespaces: Vec<(String, Rc<Scope>)>,
}

/// What looking a name up found.
pub enum Lookup<'a> {
    Found(&'a Quantity),
    /// `ns.name` where `ns` is not a namespace.
    NoNamespace {
        namespace: &'a str,
    },
    /// A name that no constant of the scope (or of the namespace it names) has.
    NoConstant {
        namespace: Option<&'a str>,
    },
}

impl Scope {
    /// Sets the constants of the scope, in order; a name given twice keeps its first value.
    pub fn set_constants(&mut self, constants: Vec<(String, Quantity)>) {
        self.index = HashMap::with_capacity(constants.len());
        for (position, (name, _)) in constants.iter().enumerate() {
            self.index.entry(name.clone()).or_insert(position);
        }
        self.constants = constants;
    }

    pub fn constant(&self, name: &str) -> Option<&Quantity> {
        self.index
            .get(name)
            .map(|&position| &self.constants[position].1)
    }

    pub fn lookup<'a>(&'a self, path: &'a str) -> Lookup<'a> {
        let Some((namespace, name)) = path.split_once('.') else {
            return match self.constant(path) {
                Some(quantity) => Lookup::Found(quantity),
                None => Lookup::NoConstant { namespace: None },
            };
        };
        let Some(scope) = self.namespace(namespace) else {
            return Lookup::NoNamespace { namespace };
        };
        match scope.constant(name) {
            Some(quantity) => Lookup::Found(quantity),
            None => Lookup::NoConstant {
                namespace: Some(namespace),
            },
        }
    }

    fn namespace(&self, name: &str) -> Option<&Scope> {
        self.namespaces
            .iter()
            .find(|(candidate, _)| candidate == name)
            .map(|(_, scope)| scope.as_ref())
    }

    /// The names a reference that found nothing could have meant: those of the namespace
    /// it names, or every name visible in this scope.
    pub fn candidates(&self, namespace: Option<&str>) -> Vec<String> {
        match namespace.and_then(|name| self.namespace(name).map(|scope| (name, scope))) {
            Some((name, scope)) => scope
                .constants
                .iter()
                .map(|(constant, _)| format!("{name}.{constant}"))
                .collect(),
            None => self.visible_names(),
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
