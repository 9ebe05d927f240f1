//! `model.safetensors`: the frozen model as named f64 tensors plus `__metadata__` (schema in
//! `export/SCHEMA.md`): the one writer ([`to_safetensors`]) and the one reader
//! ([`ModelFile::from_bytes`], [`from_safetensors`]) of the format, used by the export and by
//! the candle runtime.

mod read;
mod write;

pub use read::{ModelFile, from_safetensors};
pub use write::{canonical_header, to_safetensors};

/// Schema version of the file: `major.minor`. Readers refuse another major version.
pub const SCHEMA_VERSION: &str = "1.0";

/// The major version of [`SCHEMA_VERSION`], the one the reader accepts.
pub const SCHEMA_MAJOR: &str = "1";

/// Value of the `format` metadata key.
pub const FORMAT: &str = "hemopinn-frozen-model";

#[cfg(test)]
mod tests {
    use safetensors::tensor::{Dtype, SafeTensors, TensorView};

    use super::*;
    use crate::ExportError;
    use crate::fixture::reference_model as model;

    /// Rebuilds a file with one metadata value replaced (through the crate's own writer).
    fn with_metadata(bytes: &[u8], key: &str, value: &str) -> Vec<u8> {
        let st = SafeTensors::deserialize(bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(bytes).unwrap();
        let mut meta = header.metadata().clone().unwrap();
        meta.insert(key.into(), value.into());
        safetensors::serialize(st.tensors(), Some(meta)).unwrap()
    }

    #[test]
    fn round_trip_is_exact_and_bytes_are_deterministic() {
        let m = model();
        let bytes = to_safetensors(&m).unwrap();
        assert_eq!(bytes, to_safetensors(&m.clone()).unwrap());
        assert_eq!(from_safetensors(&bytes).unwrap(), m);
        let file = ModelFile::from_bytes(&bytes).unwrap();
        assert_eq!(
            (file.metadata["format"].as_str(), file.metadata["harmonics"].as_str()),
            (FORMAT, "2")
        );
    }

    #[test]
    fn bad_files_are_refused_with_the_reason() {
        let bytes = to_safetensors(&model()).unwrap();
        let err = |b: &[u8]| from_safetensors(b).unwrap_err().to_string();
        assert!(err(&with_metadata(&bytes, "schema_version", "2.0")).contains("schema version 2.0"));
        assert!(err(&with_metadata(&bytes, "format", "other")).contains("format 'other'"));
        assert!(err(&with_metadata(&bytes, "layers", "three")).contains("metadata 'layers' = 'three'"));
        assert!(err(&with_metadata(&bytes, "sites", "[")).contains("metadata 'sites'"));
        // A newer minor version is read.
        assert!(from_safetensors(&with_metadata(&bytes, "schema_version", "1.7")).is_ok());
        // Truncated.
        assert!(matches!(
            from_safetensors(&bytes[..bytes.len() / 2]),
            Err(ExportError::Safetensors(_))
        ));
        // A missing tensor and a wrong shape.
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        let meta = header.metadata().clone();
        let fewer: Vec<_> = st.tensors().into_iter().filter(|(n, _)| n != "lambda").collect();
        assert!(err(&safetensors::serialize(fewer, meta.clone()).unwrap()).contains("missing tensor 'lambda'"));
        let two = 2.0f64.to_le_bytes().repeat(2);
        let reshaped: Vec<_> = st
            .tensors()
            .into_iter()
            .map(|(n, t)| {
                if n == "lambda" {
                    (n, TensorView::new(Dtype::F64, vec![2], &two).unwrap())
                } else {
                    (n, t)
                }
            })
            .collect();
        assert!(
            err(&safetensors::serialize(reshaped, meta).unwrap())
                .contains("tensor 'lambda' has shape [2], expected [3]")
        );
    }

    #[test]
    fn non_finite_weights_are_refused() {
        let mut m = model();
        m.layers[1].weight[3] = f64::NAN;
        assert!(
            to_safetensors(&m)
                .unwrap_err()
                .to_string()
                .contains("'net.1.weight' contains NaN")
        );
        let mut m = model();
        m.embedding[0] = f64::INFINITY;
        assert!(matches!(to_safetensors(&m), Err(ExportError::NonFinite { name }) if name == "net.embedding"));
    }

    #[test]
    fn the_schema_major_is_the_schema_versions() {
        assert_eq!(SCHEMA_VERSION.split('.').next(), Some(SCHEMA_MAJOR));
    }
}
