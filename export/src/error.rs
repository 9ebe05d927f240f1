//! Errors of the export crate. Every variant names the item that is wrong (a tensor or metadata
//! key of `model.safetensors` as in `export/SCHEMA.md`, a vessel, a site, a file) and how.

use std::path::PathBuf;

use safetensors::Dtype;

/// Anything that can go wrong building, writing, reading or evaluating a frozen model.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The safetensors container itself is corrupt or truncated.
    #[error("not a valid safetensors file: {0}")]
    Safetensors(#[from] safetensors::SafeTensorError),
    /// The file has no `__metadata__`.
    #[error("no __metadata__ in the header: not a hemopinn model file")]
    NoMetadata,
    /// A metadata key of the schema is missing.
    #[error("metadata key '{key}' missing (export/SCHEMA.md lists the keys)")]
    MetadataKey {
        /// The key.
        key: &'static str,
    },
    /// A metadata value does not parse.
    #[error("metadata '{key}' = '{value}' is invalid: expected {expected}")]
    MetadataValue {
        /// The key.
        key: &'static str,
        /// The value found.
        value: String,
        /// What is accepted.
        expected: &'static str,
    },
    /// A JSON metadata value (`vessel_names`, `sites`, `summary`) does not parse.
    #[error("metadata '{key}' is not the JSON that export/SCHEMA.md describes: {source}")]
    MetadataJson {
        /// The key.
        key: &'static str,
        /// The parser's message.
        source: serde_json::Error,
    },
    /// A value outside its physical range.
    #[error("'{name}' = {value} is outside the plausible range [{min}, {max}]")]
    OutOfRange {
        /// Tensor name.
        name: String,
        /// Value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Two vessels of one id.
    #[error("vessel id {id} appears twice in 'vessel.id': ids must be unique")]
    DuplicateVesselId {
        /// The id.
        id: u32,
    },
    /// The file's content does not match the hash recorded at export.
    #[error(
        "the model file is corrupt or was edited: its content hash is {found}, not the {recorded} recorded at \
         export; export the model again (`hemopinn export --run DIR --out DIR`)"
    )]
    ContentHash {
        /// The hash in the metadata.
        recorded: String,
        /// The hash of the content as read.
        found: String,
    },
    /// The `format` key names another format.
    #[error("format '{found}' is not {expected}")]
    Format {
        /// The format found.
        found: String,
        /// The format this crate writes.
        expected: &'static str,
    },
    /// The file's schema major version is not the one this reader understands.
    #[error(
        "schema version {found}: this reader understands {supported} (major {major}); \
         export the model again with this version of hemopinn"
    )]
    SchemaVersion {
        /// Version in the file.
        found: String,
        /// Version this crate writes.
        supported: &'static str,
        /// The major version it reads.
        major: &'static str,
    },
    /// A tensor of the schema is missing.
    #[error("missing tensor '{name}'")]
    MissingTensor {
        /// Tensor name.
        name: String,
    },
    /// A tensor has the wrong element type.
    #[error("tensor '{name}' is {found:?}, expected {expected:?}")]
    Dtype {
        /// Tensor name.
        name: String,
        /// Type expected by the schema.
        expected: Dtype,
        /// Type found.
        found: Dtype,
    },
    /// A tensor has the wrong shape.
    #[error("tensor '{name}' has shape {found:?}, expected {expected:?}")]
    Shape {
        /// Tensor name.
        name: String,
        /// Shape expected by the schema.
        expected: Vec<usize>,
        /// Shape found.
        found: Vec<usize>,
    },
    /// A layer's weight tensor is not a matrix.
    #[error("tensor '{name}' has shape {found:?}: a layer's weights must be 2-D [inputs, outputs]")]
    NotMatrix {
        /// Tensor name.
        name: String,
        /// Shape found.
        found: Vec<usize>,
    },
    /// An array of the model has the wrong number of values.
    #[error("'{name}' has {found} values, expected {expected}")]
    Size {
        /// Tensor name of the array.
        name: String,
        /// Values expected.
        expected: usize,
        /// Values found.
        found: usize,
    },
    /// The model has no vessels or no layers.
    #[error("the model has no {what}")]
    Empty {
        /// `vessels` or `layers`.
        what: &'static str,
    },
    /// A layer does not take the width that comes before it.
    #[error(
        "layer {layer} ('net.{layer}.weight') takes {found} inputs, expected {expected} \
         (2 M + 2 features for the first layer, the previous layer's outputs after)"
    )]
    LayerInputs {
        /// Layer index.
        layer: usize,
        /// Inputs expected.
        expected: usize,
        /// Inputs found.
        found: usize,
    },
    /// The last layer does not give (u_hat, p_hat).
    #[error("the last layer has {found} outputs, expected 2 (u_hat, p_hat)")]
    Outputs {
        /// Outputs found.
        found: usize,
    },
    /// An array of the model contains NaN or Inf.
    #[error("'{name}' contains NaN or Inf")]
    NonFinite {
        /// Tensor name of the array.
        name: String,
    },
    /// A scalar of the model that must be positive is not.
    #[error("'{name}' = {value}: must be finite and positive")]
    NotPositive {
        /// Tensor name, with the component (`lambda[1]`).
        name: String,
        /// The value found.
        value: f64,
    },
    /// A per-vessel table entry is non-positive or not finite.
    #[error("vessel {vessel} ({vessel_name}): {field} = {value} is invalid: expected {expected}")]
    VesselValue {
        /// Vessel id.
        vessel: u32,
        /// Vessel name.
        vessel_name: String,
        /// Tensor name of the table.
        field: &'static str,
        /// The value found.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A `vessel.id` entry is not a u32.
    #[error("'vessel.id'[{index}] = {value} is not a vessel id (0..=4294967295)")]
    VesselId {
        /// Position in the table.
        index: usize,
        /// The value found.
        value: i64,
    },
    /// A named site points outside the model.
    #[error("site '{site}': vessel {vessel} / xi {xi} out of range (the model has {vessels} vessels; xi in [0, 1])")]
    Site {
        /// Site name.
        site: String,
        /// Its vessel index.
        vessel: usize,
        /// Its relative position.
        xi: f64,
        /// Vessels of the model.
        vessels: usize,
    },
    /// An evaluation point is out of range.
    #[error(transparent)]
    Point(#[from] crate::point::PointError),
    /// protobuf failed to encode a graph.
    #[cfg(feature = "onnx")]
    #[error("protobuf: {0}")]
    Protobuf(#[from] protobuf::Error),
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file (or its folder).
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}
