//! Weights as safetensors, named so a PyTorch user can load them into
//! `nn.Sequential(OrderedDict(fc1=nn.Linear(i, h), act=nn.Tanh(), fc2=nn.Linear(h, o)))`
//! with the prefix stripped: `{net}.fc1.weight` (`h x i`), `{net}.fc1.bias`, `{net}.fc2.weight`
//! (`o x h`), `{net}.fc2.bias`, all `F32`. A network trained with `learn.scale_inputs` also has
//! `{net}.input_scale` (`i`): it takes the raw observation times this, element by element.
//!
//! ```python
//! from safetensors.torch import load_file
//! w = load_file("weights.safetensors")   # keys such as "P.fc1.weight"
//! x = obs * w["P.input_scale"] if "P.input_scale" in w else obs
//! ```

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use thiserror::Error;

use super::mlp::{Mlp, MlpShape};

/// Why weights could not be saved or loaded.
#[derive(Debug, Error)]
pub enum WeightsError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not a safetensors file, or a damaged one.
    #[error("{path}: not a readable safetensors file ({reason})")]
    Format {
        /// The file.
        path: String,
        /// What the parser said.
        reason: String,
    },
    /// A tensor the network needs is not in the file.
    #[error("{path}: tensor `{name}` is missing (the file holds: {present})")]
    Missing {
        /// The file.
        path: String,
        /// The tensor name.
        name: String,
        /// The names that are there.
        present: String,
    },
    /// A tensor has the wrong shape or dtype.
    #[error("{path}: tensor `{name}` is {found}, expected F32 {expected:?}")]
    Mismatch {
        /// The file.
        path: String,
        /// The tensor name.
        name: String,
        /// Dtype and shape found.
        found: String,
        /// The shape expected.
        expected: Vec<usize>,
    },
}

fn tensor_specs(prefix: &str, s: MlpShape) -> [(String, Vec<usize>); 4] {
    [
        (format!("{prefix}.fc1.weight"), vec![s.hidden, s.input]),
        (format!("{prefix}.fc1.bias"), vec![s.hidden]),
        (format!("{prefix}.fc2.weight"), vec![s.output, s.hidden]),
        (format!("{prefix}.fc2.bias"), vec![s.output]),
    ]
}

/// The transpose of a row-major `rows x cols` matrix.
fn transpose(m: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; m.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = m[r * cols + c];
        }
    }
    t
}

fn to_le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The metadata key of the file's checksum.
const CHECKSUM_KEY: &str = "crc32c";

/// CRC-32C over every tensor's name and bytes, in name order: what a flipped bit changes.
/// (Readers other than slicc ignore metadata, so PyTorch still loads the file.)
fn checksum<'a>(tensors: impl Iterator<Item = (&'a str, &'a [u8])>) -> u32 {
    let mut sorted: Vec<(&str, &[u8])> = tensors.collect();
    sorted.sort_by(|a, b| a.0.cmp(b.0));
    sorted.iter().fold(0, |crc, (name, bytes)| {
        crc32c::crc32c_append(crc32c::crc32c_append(crc, name.as_bytes()), bytes)
    })
}

/// Serialises named networks (and string metadata) to safetensors bytes, with a checksum of
/// the tensors in the metadata.
pub fn to_bytes(
    nets: &[(&str, &Mlp)],
    mut metadata: HashMap<String, String>,
) -> Result<Vec<u8>, safetensors::SafeTensorError> {
    let mut buffers: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (prefix, net) in nets {
        let s = net.shape();
        let logical = net.logical_params();
        let l = s.logical_layers(&logical);
        let w1 = transpose(l.w1, s.input, s.hidden);
        let parts = [&w1[..], l.b1, l.w2, l.b2];
        for ((name, shape), data) in tensor_specs(prefix, net.shape()).into_iter().zip(parts) {
            buffers.push((name, shape, to_le_bytes(data)));
        }
        if let Some(scale) = net.input_scale() {
            buffers.push((
                format!("{prefix}.input_scale"),
                vec![s.input],
                to_le_bytes(scale),
            ));
        }
    }
    let crc = checksum(buffers.iter().map(|(n, _, b)| (n.as_str(), b.as_slice())));
    // The header's metadata map is written in hash order: with two keys the bytes of the file
    // would differ from run to run. So the checksum joins the one key there is (as a field of
    // its JSON object, e.g. `slicc`'s), or is the only key.
    match metadata.len() {
        0 => {
            metadata.insert(CHECKSUM_KEY.to_owned(), crc.to_string());
        }
        1 => {
            let value = metadata.values_mut().next().expect("one entry");
            if let Some(rest) = value.strip_prefix('{') {
                let sep = if rest.trim_start().starts_with('}') {
                    ""
                } else {
                    ","
                };
                *value = format!("{{\"{CHECKSUM_KEY}\":{crc}{sep}{rest}");
            }
        }
        _ => {}
    }
    let views = buffers
        .iter()
        .map(|(name, shape, bytes)| {
            TensorView::new(Dtype::F32, shape.clone(), bytes).map(|v| (name.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()?;
    safetensors::serialize(views, Some(metadata))
}

/// Fills named networks from safetensors `bytes`; `path` is only for messages. Every tensor
/// is checked for dtype and shape before any network is changed.
pub fn from_bytes(
    bytes: &[u8],
    path: &str,
    nets: &mut [(&str, &mut Mlp)],
) -> Result<(), WeightsError> {
    let st = SafeTensors::deserialize(bytes).map_err(|e| WeightsError::Format {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    // Files written since the checksum was added carry one: a damaged file is refused.
    let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| WeightsError::Format {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    let recorded = meta.metadata().as_ref().and_then(|m| {
        m.get(CHECKSUM_KEY).cloned().or_else(|| {
            m.values().find_map(|v| {
                serde_json::from_str::<serde_json::Value>(v)
                    .ok()?
                    .get(CHECKSUM_KEY)
                    .map(|c| c.to_string())
            })
        })
    });
    if let Some(want) = recorded {
        let got = checksum(st.tensors().iter().map(|(n, v)| (n.as_str(), v.data())));
        if want.parse::<u32>().ok() != Some(got) {
            return Err(WeightsError::Format {
                path: path.to_owned(),
                reason: format!(
                    "checksum mismatch (metadata {want}, tensors {got}): the file is damaged"
                ),
            });
        }
    }
    let mut loaded: Vec<(Vec<f32>, Option<Vec<f32>>)> = Vec::new();
    for (prefix, net) in nets.iter() {
        let mut params = Vec::with_capacity(net.shape().parameter_count());
        for (name, shape) in tensor_specs(prefix, net.shape()) {
            let view = st.tensor(&name).map_err(|_| {
                let mut names = st.names();
                names.sort();
                WeightsError::Missing {
                    path: path.to_owned(),
                    name: name.clone(),
                    present: names.join(", "),
                }
            })?;
            if view.dtype() != Dtype::F32 || view.shape() != shape.as_slice() {
                return Err(WeightsError::Mismatch {
                    path: path.to_owned(),
                    name,
                    found: format!("{:?} {:?}", view.dtype(), view.shape()),
                    expected: shape,
                });
            }
            params.extend(
                view.data()
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            );
        }
        // A trained network's weights are finite (a run refuses to save others): a NaN or
        // an infinity here is a damaged or foreign file, said so the same way to every reader.
        if let Some(i) = params.iter().position(|w| !w.is_finite()) {
            return Err(WeightsError::Format {
                path: path.to_owned(),
                reason: format!(
                    "network `{prefix}` holds {} at weight {i}: slicc writes finite weights only, \
                     so the file is damaged or was not written by a slicc run",
                    params[i]
                ),
            });
        }
        // fc1.weight is PyTorch's `hidden x input`; the network keeps `input x hidden`.
        let s = net.shape();
        let w1 = transpose(&params[..s.hidden * s.input], s.hidden, s.input);
        params[..s.hidden * s.input].copy_from_slice(&w1);
        // Optional: only networks trained with `learn.scale_inputs` have one.
        let name = format!("{prefix}.input_scale");
        let scale = match st.tensor(&name) {
            Err(_) => None,
            Ok(view) => {
                if view.dtype() != Dtype::F32 || view.shape() != [s.input] {
                    return Err(WeightsError::Mismatch {
                        path: path.to_owned(),
                        name,
                        found: format!("{:?} {:?}", view.dtype(), view.shape()),
                        expected: vec![s.input],
                    });
                }
                let scale: Vec<f32> = view
                    .data()
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect();
                if let Some(bad) = scale.iter().find(|v| !v.is_finite() || **v == 0.0) {
                    return Err(WeightsError::Format {
                        path: path.to_owned(),
                        reason: format!(
                            "tensor `{name}` holds {bad}; every input factor must be finite and non-zero"
                        ),
                    });
                }
                Some(scale)
            }
        };
        loaded.push((params, scale));
    }
    for ((_, net), (params, scale)) in nets.iter_mut().zip(loaded) {
        let s = net.shape();
        let scattered = s.scatter(&params, net.params_mut());
        debug_assert!(scattered, "every tensor's shape was checked above");
        net.set_input_scale(scale.as_deref());
    }
    Ok(())
}

/// The string metadata of the safetensors file at `path` (empty if it has none).
pub fn read_metadata(path: &Path) -> Result<HashMap<String, String>, WeightsError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| WeightsError::Io {
        path: shown.clone(),
        source,
    })?;
    let (_, metadata) = SafeTensors::read_metadata(&bytes).map_err(|e| WeightsError::Format {
        path: shown,
        reason: e.to_string(),
    })?;
    Ok(metadata.metadata().clone().unwrap_or_default())
}

/// Loads named networks from the safetensors file at `path`.
pub fn load(path: &Path, nets: &mut [(&str, &mut Mlp)]) -> Result<(), WeightsError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| WeightsError::Io {
        path: shown.clone(),
        source,
    })?;
    from_bytes(&bytes, &shown, nets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Init;

    fn net(input: usize, output: usize, seed: u64) -> Mlp {
        let shape = MlpShape {
            input,
            hidden: 6,
            output,
        };
        Mlp::new(shape, Init::Pytorch, &mut crate::test_stream(seed))
    }

    #[test]
    fn a_file_holding_a_non_finite_weight_is_refused_as_damaged_naming_the_weight() {
        let mut bad = net(3, 5, 9);
        bad.params_mut()[2] = f32::NAN;
        let bytes = to_bytes(&[("Q", &bad)], HashMap::new()).unwrap();
        let path =
            std::env::temp_dir().join(format!("slicc-nan-{}.safetensors", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        let mut into = net(3, 5, 1);
        let e = load(&path, &mut [("Q", &mut into)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("holds NaN at weight") && e.contains("damaged"),
            "{e}"
        );
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn saved_tensors_compute_the_network_the_way_pytorch_would() {
        let net = net(3, 5, 9);
        let bytes = to_bytes(&[("Q", &net)], HashMap::new()).unwrap();
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let get = |n: &str| -> Vec<f32> {
            st.tensor(n)
                .unwrap()
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        };
        let (w1, b1, w2, b2) = (
            get("Q.fc1.weight"),
            get("Q.fc1.bias"),
            get("Q.fc2.weight"),
            get("Q.fc2.bias"),
        );
        let x = [0.3f32, -1.2, 0.7];
        // nn.Linear: y = x Wᵀ + b with W of shape (out, in).
        let h: Vec<f64> = (0..6)
            .map(|j| {
                let z: f64 =
                    b1[j] as f64 + (0..3).map(|k| (w1[j * 3 + k] * x[k]) as f64).sum::<f64>();
                z.tanh()
            })
            .collect();
        let mut hidden = vec![0.0; net.shape().hidden_len(1)];
        let mut out = vec![0.0; 5];
        net.forward(&x, 1, &mut hidden, &mut out);
        for o in 0..5 {
            let y: f64 = b2[o] as f64 + (0..6).map(|j| w2[o * 6 + j] as f64 * h[j]).sum::<f64>();
            assert!(
                (out[o] as f64 - y).abs() < 1e-5,
                "output {o}: {} vs {y}",
                out[o]
            );
        }
    }

    #[test]
    fn round_trips_and_checks_shapes() {
        let p = net(8, 81, 1);
        let i = net(4, 9, 2);
        let bytes = to_bytes(&[("P", &p), ("I", &i)], HashMap::new()).unwrap();
        let mut p2 = net(8, 81, 3);
        let mut i2 = net(4, 9, 4);
        from_bytes(&bytes, "w", &mut [("P", &mut p2), ("I", &mut i2)]).unwrap();
        assert_eq!(p, p2);
        assert_eq!(i, i2);

        let mut wrong = net(8, 9, 5);
        let before = wrong.clone();
        let e = from_bytes(&bytes, "w.safetensors", &mut [("P", &mut wrong)]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("w.safetensors") && msg.contains("P.fc2.weight"),
            "{msg}"
        );
        assert_eq!(wrong, before, "a failed load must not change the network");

        // An input scale travels with its network, and a load without one clears it.
        let mut scaled = net(4, 9, 6);
        scaled.set_input_scale(Some(&[1.0, 1.0, 0.5, 4.0]));
        let with_scale = to_bytes(&[("I", &scaled)], HashMap::new()).unwrap();
        from_bytes(&with_scale, "w", &mut [("I", &mut i2)]).unwrap();
        assert_eq!(i2, scaled);
        from_bytes(&bytes, "w", &mut [("I", &mut i2)]).unwrap();
        assert_eq!(i2, i);

        let e = from_bytes(&bytes, "w", &mut [("C", &mut wrong)]).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
        let e = from_bytes(&bytes[..bytes.len() / 2], "w", &mut [("P", &mut p2)]).unwrap_err();
        assert!(matches!(e, WeightsError::Format { .. }), "{e}");
        // A flipped bit in a weight is caught by the checksum, and nothing is changed.
        let mut flipped = bytes.clone();
        let last = flipped.len() - 3;
        flipped[last] ^= 0x10;
        let before = p2.clone();
        let e = from_bytes(
            &flipped,
            "w.safetensors",
            &mut [("P", &mut p2), ("I", &mut i2)],
        )
        .unwrap_err();
        assert!(e.to_string().contains("checksum mismatch"), "{e}");
        assert_eq!(p2, before);
    }
}
