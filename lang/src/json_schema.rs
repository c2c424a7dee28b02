//! The JSON Schema of the TOML form, generated from the [schema](crate::schema), so that
//! taplo and editors offer completion, hover docs and key checking for `.toml` task files.

use serde_json::{Map, Value, json};

use crate::schema::{Field, ROOT, Shape};

const IDENTIFIER: &str = "^[A-Za-z_][A-Za-z0-9_]*$";

/// The schema, draft-07 (the draft taplo reads).
pub fn json_schema() -> Value {
    let mut schema = section(ROOT);
    if let Value::Object(object) = &mut schema {
        object.insert(
            "$schema".into(),
            json!("http://json-schema.org/draft-07/schema#"),
        );
        object.insert("title".into(), json!("taskc task file"));
        object.insert(
            "description".into(),
            json!("A robot manipulation task for taskc, TOML form. Quantities with units are strings such as \"0.1 s\" or \"[0, 0, 90] deg\"."),
        );
    }
    schema
}

fn section(fields: &[Field]) -> Value {
    let mut properties = Map::new();
    for field in fields {
        let mut property = shape(&field.shape);
        if let Value::Object(object) = &mut property {
            object.insert("description".into(), json!(field.doc));
        }
        properties.insert(field.key.into(), property);
    }
    json!({ "type": "object", "properties": properties, "additionalProperties": false })
}

fn shape(of: &Shape) -> Value {
    match of {
        Shape::Quantity => json!({
            "anyOf": [
                { "type": "number" },
                { "type": "array", "items": { "type": "number" } },
                { "type": "string", "description": "A value with its unit, or the name of a constant." }
            ]
        }),
        Shape::Integer => json!({ "anyOf": [{ "type": "integer" }, { "type": "string" }] }),
        Shape::Integers => json!({ "type": "array", "items": { "type": "integer", "minimum": 1 } }),
        Shape::Name => json!({ "type": "string", "pattern": IDENTIFIER }),
        Shape::Choice(options) => json!({ "type": "string", "enum": options }),
        Shape::Space => json!({ "type": "string", "pattern": "^(R[1-9][0-9]*|quat)$" }),
        Shape::Str => json!({ "type": "string" }),
        Shape::Bool => json!({ "type": "boolean" }),
        Shape::Names => json!({ "type": "array", "items": { "type": "string" } }),
        Shape::Section(fields) => section(fields),
        Shape::Map { item, .. } => map(item),
        Shape::ValueOrMap { value, item, .. } => json!({ "anyOf": [shape(value), map(item)] }),
    }
}

fn map(item: &Shape) -> Value {
    json!({
        "type": "object",
        "propertyNames": { "pattern": IDENTIFIER },
        "additionalProperties": shape(item)
    })
}
