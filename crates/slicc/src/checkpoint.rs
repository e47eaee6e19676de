//! Snapshots of everything a run needs to continue exactly: named flat tensors (weights, Adam
//! moments, the replay buffer) plus JSON values (counters, generator states), stored in one
//! safetensors file whose metadata holds the JSON and a CRC-32C over all of it.

use std::collections::{BTreeMap, HashMap};

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::Serialize;
use serde::de::DeserializeOwned;
use thiserror::Error;

/// The version of the snapshot layout; a file with another version is refused.
pub const FORMAT_VERSION: u64 = 1;

const META_KEY: &str = "slicc_state";
const CRC_KEY: &str = "crc32c";

/// A snapshot could not be read.
#[derive(Debug, Error)]
pub enum StateError {
    /// Not a safetensors file, truncated, or damaged beyond parsing.
    #[error("{source_name}: not a readable checkpoint ({reason})")]
    Format {
        /// The file.
        source_name: String,
        /// What failed.
        reason: String,
    },
    /// The checksum does not match: the file was changed or damaged after writing.
    #[error(
        "{source_name}: checksum mismatch (stored {stored}, computed {computed}): the file is corrupt"
    )]
    Checksum {
        /// The file.
        source_name: String,
        /// Checksum in the file.
        stored: String,
        /// Checksum of the contents.
        computed: String,
    },
    /// Written by an incompatible version.
    #[error(
        "{source_name}: checkpoint format version {found}, this slicc reads version {FORMAT_VERSION}"
    )]
    Version {
        /// The file.
        source_name: String,
        /// Version found.
        found: u64,
    },
    /// An entry is missing or has the wrong size or type.
    #[error("{source_name}: entry `{name}` {problem}")]
    Entry {
        /// The file.
        source_name: String,
        /// The entry.
        name: String,
        /// What is wrong.
        problem: String,
    },
}

#[derive(Debug, Clone)]
enum Tensor {
    F32(Vec<f32>),
    U64(Vec<u64>),
    U8(Vec<u8>),
}

impl Tensor {
    fn bytes(&self) -> Vec<u8> {
        match self {
            Self::F32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Self::U64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Self::U8(v) => v.clone(),
        }
    }
    fn dtype(&self) -> Dtype {
        match self {
            Self::F32(_) => Dtype::F32,
            Self::U64(_) => Dtype::U64,
            Self::U8(_) => Dtype::U8,
        }
    }
    fn len(&self) -> usize {
        match self {
            Self::F32(v) => v.len(),
            Self::U64(v) => v.len(),
            Self::U8(v) => v.len(),
        }
    }
}

/// Collects a snapshot.
#[derive(Debug, Default)]
pub struct StateWriter {
    tensors: BTreeMap<String, Tensor>,
    values: serde_json::Map<String, serde_json::Value>,
}

impl StateWriter {
    /// An empty snapshot.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a float tensor.
    pub fn f32s(&mut self, name: &str, data: &[f32]) {
        self.tensors
            .insert(name.to_owned(), Tensor::F32(data.to_vec()));
    }

    /// Adds an integer tensor.
    pub fn u64s(&mut self, name: &str, data: impl IntoIterator<Item = u64>) {
        self.tensors
            .insert(name.to_owned(), Tensor::U64(data.into_iter().collect()));
    }

    /// Adds a byte tensor (flags).
    pub fn u8s(&mut self, name: &str, data: impl IntoIterator<Item = u8>) {
        self.tensors
            .insert(name.to_owned(), Tensor::U8(data.into_iter().collect()));
    }

    /// Adds a JSON value (counters, generator states, configs).
    pub fn value<T: Serialize + ?Sized>(&mut self, name: &str, value: &T) {
        let v = serde_json::to_value(value).expect("snapshot values serialise to JSON");
        self.values.insert(name.to_owned(), v);
    }

    fn checksum(json: &str, tensors: &BTreeMap<String, Vec<u8>>) -> u32 {
        let mut crc = crc32c::crc32c(json.as_bytes());
        for (name, bytes) in tensors {
            crc = crc32c::crc32c_append(crc, name.as_bytes());
            crc = crc32c::crc32c_append(crc, bytes);
        }
        crc
    }

    /// The snapshot as safetensors bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.to_bytes_as_version(FORMAT_VERSION)
    }

    /// The snapshot stamped with another format version (to test that readers refuse it).
    fn to_bytes_as_version(&self, version: u64) -> Vec<u8> {
        let mut values = self.values.clone();
        values.insert("format_version".into(), version.into());
        let json = serde_json::Value::Object(values).to_string();
        let bytes: BTreeMap<String, Vec<u8>> = self
            .tensors
            .iter()
            .map(|(k, t)| (k.clone(), t.bytes()))
            .collect();
        let crc = Self::checksum(&json, &bytes);
        let views: Vec<(String, TensorView)> = self
            .tensors
            .iter()
            .map(|(k, t)| {
                let view = TensorView::new(t.dtype(), vec![t.len()], &bytes[k])
                    .expect("sizes match by construction");
                (k.clone(), view)
            })
            .collect();
        let meta = HashMap::from([
            (META_KEY.to_owned(), json),
            (CRC_KEY.to_owned(), format!("{crc:08x}")),
        ]);
        safetensors::serialize(views, Some(meta)).expect("a snapshot serialises")
    }
}

/// Reads a snapshot written by [`StateWriter`], after verifying its checksum and version.
#[derive(Debug)]
pub struct StateReader {
    source_name: String,
    tensors: BTreeMap<String, (Dtype, Vec<u8>)>,
    values: serde_json::Map<String, serde_json::Value>,
}

impl StateReader {
    /// Parses and verifies `bytes`; `source_name` names the file in errors.
    pub fn from_bytes(bytes: &[u8], source_name: &str) -> Result<Self, StateError> {
        let format = |reason: String| StateError::Format {
            source_name: source_name.to_owned(),
            reason,
        };
        let st = SafeTensors::deserialize(bytes).map_err(|e| format(e.to_string()))?;
        let (_, metadata) = SafeTensors::read_metadata(bytes).map_err(|e| format(e.to_string()))?;
        let meta = metadata
            .metadata()
            .clone()
            .ok_or_else(|| format("no slicc metadata".into()))?;
        let json = meta
            .get(META_KEY)
            .ok_or_else(|| format("no slicc metadata".into()))?;
        let stored = meta
            .get(CRC_KEY)
            .ok_or_else(|| format("no checksum".into()))?;
        let tensors: BTreeMap<String, (Dtype, Vec<u8>)> = st
            .iter()
            .map(|(k, v)| (k.to_owned(), (v.dtype(), v.data().to_vec())))
            .collect();
        let plain: BTreeMap<String, Vec<u8>> = tensors
            .iter()
            .map(|(k, (_, b))| (k.clone(), b.clone()))
            .collect();
        let computed = format!("{:08x}", StateWriter::checksum(json, &plain));
        if &computed != stored {
            return Err(StateError::Checksum {
                source_name: source_name.to_owned(),
                stored: stored.clone(),
                computed,
            });
        }
        let values: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(json).map_err(|e| format(e.to_string()))?;
        let found = values
            .get("format_version")
            .and_then(|v| v.as_u64())
            .unwrap_or(0);
        if found != FORMAT_VERSION {
            return Err(StateError::Version {
                source_name: source_name.to_owned(),
                found,
            });
        }
        Ok(Self {
            source_name: source_name.to_owned(),
            tensors,
            values,
        })
    }

    fn entry(&self, name: &str, problem: impl Into<String>) -> StateError {
        StateError::Entry {
            source_name: self.source_name.clone(),
            name: name.to_owned(),
            problem: problem.into(),
        }
    }

    fn raw(&self, name: &str, dtype: Dtype, len: usize) -> Result<&[u8], StateError> {
        let (d, bytes) = self
            .tensors
            .get(name)
            .ok_or_else(|| self.entry(name, "is missing"))?;
        let want = len * dtype.bitsize() / 8;
        if *d != dtype || bytes.len() != want {
            return Err(self.entry(
                name,
                format!(
                    "is {d:?} with {} bytes, expected {dtype:?} with {want} (a different config?)",
                    bytes.len()
                ),
            ));
        }
        Ok(bytes)
    }

    /// Fills `out` from a float tensor of exactly its length.
    pub fn f32s_into(&self, name: &str, out: &mut [f32]) -> Result<(), StateError> {
        let bytes = self.raw(name, Dtype::F32, out.len())?;
        for (o, b) in out.iter_mut().zip(bytes.chunks_exact(4)) {
            *o = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
        Ok(())
    }

    /// An integer tensor of length `len`.
    pub fn u64s(&self, name: &str, len: usize) -> Result<Vec<u64>, StateError> {
        let bytes = self.raw(name, Dtype::U64, len)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }

    /// A byte tensor of length `len`.
    pub fn u8s(&self, name: &str, len: usize) -> Result<&[u8], StateError> {
        self.raw(name, Dtype::U8, len)
    }

    /// Whether a tensor is present.
    pub fn has(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }

    /// A JSON value.
    pub fn value<T: DeserializeOwned>(&self, name: &str) -> Result<T, StateError> {
        let v = self
            .values
            .get(name)
            .ok_or_else(|| self.entry(name, "is missing"))?;
        serde_json::from_value(v.clone()).map_err(|e| self.entry(name, format!("is invalid: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<u8> {
        let mut w = StateWriter::new();
        w.f32s("a", &[1.0, 2.5]);
        w.u64s("n", [7, 8, 9]);
        w.u8s("f", [1, 0]);
        w.value("episode", &42u64);
        w.to_bytes()
    }

    #[test]
    fn round_trips() {
        let r = StateReader::from_bytes(&sample(), "s").unwrap();
        let mut a = [0.0; 2];
        r.f32s_into("a", &mut a).unwrap();
        assert_eq!(a, [1.0, 2.5]);
        assert_eq!(r.u64s("n", 3).unwrap(), vec![7, 8, 9]);
        assert_eq!(r.u8s("f", 2).unwrap(), &[1, 0]);
        assert_eq!(r.value::<u64>("episode").unwrap(), 42);
        let e = r.f32s_into("a", &mut [0.0; 3]).unwrap_err().to_string();
        assert!(e.contains("`a`") && e.contains("expected"), "{e}");
        assert!(
            r.value::<u64>("nope")
                .unwrap_err()
                .to_string()
                .contains("missing")
        );
    }

    #[test]
    fn another_format_version_is_refused_by_name() {
        let mut w = StateWriter::new();
        w.value("episode", &1u64);
        let e = StateReader::from_bytes(&w.to_bytes_as_version(2), "old.safetensors").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, StateError::Version { found: 2, .. }), "{msg}");
        assert!(
            msg.contains("old.safetensors")
                && msg.contains("version 2")
                && msg.contains("version 1"),
            "{msg}"
        );
    }

    #[test]
    fn every_single_bit_flip_in_the_data_is_caught() {
        let bytes = sample();
        let header = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        for i in 8 + header..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                assert!(
                    StateReader::from_bytes(&b, "s").is_err(),
                    "byte {i} bit {bit}"
                );
            }
        }
        // Truncation at any point is an error too, never a panic.
        for len in 0..bytes.len() {
            assert!(StateReader::from_bytes(&bytes[..len], "s").is_err());
        }
    }
}
