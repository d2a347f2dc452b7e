//! The JSON Schema of each message type, derived from the type
//! ([`schemars`]) rather than written beside it, so the two cannot drift.
//!
//! The schemas describe what the writer emits, and are read by two readers
//! with different needs:
//!
//! - **Every key is required.** The schemas describe serialisation
//!   (schemars' serialize contract): the writer always emits every field
//!   (empty arrays, `null` for an absent `Option`), so a reader can rely on
//!   each key being there.
//! - **No stray keys.** Every struct is `#[serde(deny_unknown_fields)]`, so
//!   its schema has `additionalProperties: false` and the reader refuses
//!   what the schema refuses.
//! - **Everything inline.** Foxglove's schema reader follows neither `$ref`
//!   nor `$defs`, and wants every field to have a single `type`, every array
//!   its `items`, every object its `properties`, and integer enumerations as
//!   `oneOf` constants ([`LineType`](super::foxglove::LineType)).
//! - **Numbers are `number`.** serde_json writes a non-finite `f64` as
//!   `null`; only `Option<f64>` fields, whose `None` is `null` by design,
//!   allow it (`["number", "null"]`). A plain `f64` stays `number`, as
//!   Foxglove's reader takes no list of types.
//!
//! The root's `title` is the channel's schema name
//! ([`MessageSchema::SCHEMA_NAME`]); nested objects carry Foxglove's names
//! as titles (`foxglove.Vector3`, `time`, …), and each description is the
//! field's or type's doc comment.

use schemars::generate::SchemaSettings;

use super::topics::MessageSchema;

/// The JSON Schema of `M`'s messages, as the text of a schema record.
pub(crate) fn json_schema<M: MessageSchema + ?Sized>() -> String {
    let mut schema = SchemaSettings::draft2020_12()
        .for_serialize()
        .with(|settings| settings.inline_subschemas = true)
        .into_generator()
        .into_root_schema_for::<M>();
    schema.insert("title".into(), M::SCHEMA_NAME.into());
    schema.to_value().to_string()
}
