//! `model.safetensors`: the frozen model as named f64 tensors plus `__metadata__` (schema in
//! `export/SCHEMA.md`): the one writer ([`to_safetensors`]) and the one reader
//! ([`ModelFile::from_bytes`], [`from_safetensors`]) of the format, used by the export and by
//! the candle runtime.

mod read;
mod write;

pub use read::{ModelFile, from_safetensors};
pub use write::{canonical_header, to_safetensors};

/// Schema version of the file: `major.minor`. Readers refuse another major version. 1.1 added
/// the content hash ([`CONTENT_HASH_KEY`]), 1.2 the optional model card (`card`).
pub const SCHEMA_VERSION: &str = "1.2";

/// Metadata key of the content hash: the SHA-256 (hex) of every other metadata entry and the
/// data section ([`content_hash`]), written at export and checked on every load, so that a
/// corrupted or edited file is refused rather than evaluated.
pub const CONTENT_HASH_KEY: &str = "content_sha256";

/// The content hash of a file: SHA-256 over its metadata entries other than
/// [`CONTENT_HASH_KEY`] (sorted by key, each `key NUL value NUL`) and then its data section
/// (the tensor bytes after the header), as lowercase hex.
pub fn content_hash(metadata: &std::collections::BTreeMap<String, String>, data: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for (k, v) in metadata.iter().filter(|(k, _)| k.as_str() != CONTENT_HASH_KEY) {
        h.update(k.as_bytes());
        h.update([0]);
        h.update(v.as_bytes());
        h.update([0]);
    }
    h.update(data);
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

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

    /// Rebuilds a file with one metadata value replaced (through the crate's own writer),
    /// its content hash made again so that the reader sees the edit itself.
    fn with_metadata(bytes: &[u8], key: &str, value: &str) -> Vec<u8> {
        let st = SafeTensors::deserialize(bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(bytes).unwrap();
        let mut meta = header.metadata().clone().unwrap();
        meta.insert(key.into(), value.into());
        sealed(st.tensors(), meta)
    }

    /// A file of `tensors` and `meta` with its content hash made for them.
    fn sealed(tensors: Vec<(String, TensorView<'_>)>, meta: std::collections::HashMap<String, String>) -> Vec<u8> {
        let unsealed = safetensors::serialize(tensors.clone(), Some(meta.clone())).unwrap();
        let n = u64::from_le_bytes(unsealed[..8].try_into().unwrap()) as usize;
        let mut meta: std::collections::BTreeMap<String, String> = meta.into_iter().collect();
        meta.insert(CONTENT_HASH_KEY.into(), content_hash(&meta, &unsealed[8 + n..]));
        safetensors::serialize(tensors, Some(meta.into_iter().collect())).unwrap()
    }

    #[test]
    fn a_changed_byte_or_metadata_value_fails_the_content_hash() {
        let bytes = to_safetensors(&model()).unwrap();
        let err = |b: &[u8]| from_safetensors(b).unwrap_err().to_string();
        // The last 64 bytes of the data section (tensor values) flipped.
        let mut flipped = bytes.clone();
        let end = flipped.len();
        for b in &mut flipped[end - 64..] {
            *b = !*b;
        }
        assert!(err(&flipped).contains("content hash"), "{}", err(&flipped));
        // A metadata value edited without the hash (the period as a 30 bpm heart rate).
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        let mut meta = header.metadata().clone().unwrap();
        meta.insert("heart_rate_bpm".into(), "30".into());
        let edited = safetensors::serialize(st.tensors(), Some(meta.clone())).unwrap();
        assert!(err(&edited).contains("content hash"), "{}", err(&edited));
        // A 1.1 file without its hash is refused; a 1.0 file (before hashes) is read.
        meta.remove(CONTENT_HASH_KEY);
        meta.insert(
            "heart_rate_bpm".into(),
            header.metadata().as_ref().unwrap()["heart_rate_bpm"].clone(),
        );
        let unsealed = safetensors::serialize(st.tensors(), Some(meta.clone())).unwrap();
        assert!(err(&unsealed).contains("content_sha256"), "{}", err(&unsealed));
        meta.insert("schema_version".into(), "1.0".into());
        assert!(from_safetensors(&safetensors::serialize(st.tensors(), Some(meta)).unwrap()).is_ok());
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
        // A card travels in the metadata; one that does not parse is refused by name.
        let mut m = model();
        m.card = Some(crate::card::example(true));
        let bytes = to_safetensors(&m).unwrap();
        assert_eq!(from_safetensors(&bytes).unwrap(), m);
        let err = from_safetensors(&with_metadata(&bytes, "card", "{}"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("metadata 'card'"), "{err}");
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
        let meta = header.metadata().clone().unwrap();
        let fewer: Vec<_> = st.tensors().into_iter().filter(|(n, _)| n != "lambda").collect();
        assert!(err(&sealed(fewer, meta.clone())).contains("missing tensor 'lambda'"));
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
        assert!(err(&sealed(reshaped, meta)).contains("tensor 'lambda' has shape [2], expected [3]"));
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
