//! A trained run's policy networks as ONNX models, for deployment without slicc (onnxruntime,
//! TensorRT, a robot's own runtime).
//!
//! One model per network of [`Learner::networks`] (SLiCC: `P` and `I`), with the policy
//! weights that greedy evaluation and `slicc inspect` use. Each model is the network of
//! Fig. 4 as it runs here:
//!
//! ```text
//! obs [batch, i] --Mul(input_scale)--> Gemm(fc1, transB) --> Tanh --> Gemm(fc2, transB) --> q [batch, o]
//! ```
//!
//! (the `Mul` only for networks trained with `learn.scale_inputs`). The batch dimension is
//! dynamic. The model's metadata says what the input and output values are: `observation`
//! (the order of the observed values), `output_layout` (for P's 81 outputs `9 * a_P + a_I`)
//! and `action_names` (the 9 actions), so that nobody has to reverse-engineer the tensors.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use prost::Message;
use thiserror::Error;

use crate::env::task::agent_names;
use crate::learn::Learner;
use crate::nn::Mlp;
use crate::train::RunConfig;

/// The ONNX IR version written (8: ONNX 1.10 and later, onnxruntime 1.10 and later).
pub const IR_VERSION: i64 = 8;
/// The operator set the models use (Gemm, Tanh and Mul are unchanged since 13).
pub const OPSET: i64 = 17;

/// Why a model could not be written.
#[derive(Debug, Error)]
pub enum ExportError {
    /// Creating the directory or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// What the exported network computes, for the model's metadata and input/output names.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkMeaning {
    /// The network's name in the run (`P`, `I`, `I1`, `C`, ...).
    pub network: String,
    /// The input's name: `obs_p` for P's observation of every robot, `obs_i` for a follower's.
    pub input: String,
    /// The output's name: `q_p`, `q_i`, ...
    pub output: String,
    /// The observed values in order, e.g. `x_P, y_P, theta_P, v_P, x_I, y_I, theta_I, v_I`.
    pub observation: Vec<String>,
    /// How the outputs are indexed, e.g. `9 * a_P + a_I`.
    pub output_layout: String,
}

/// What network `name` of a run with `followers` followers means: its input, its
/// outputs and their layout.
pub fn meaning(name: &str, net: &Mlp, followers: usize, actions: usize) -> NetworkMeaning {
    let agents = agent_names(followers);
    let robots_seen = net.shape().input / 4;
    // A network seeing every robot is P's (or the centralized one's); else a follower's.
    let seen: Vec<&str> = if robots_seen == agents.len() {
        agents.to_vec()
    } else {
        vec![agents.iter().copied().find(|a| *a == name).unwrap_or(name)]
    };
    let observation = seen
        .iter()
        .flat_map(|a| ["x", "y", "theta", "v"].map(|q| format!("{q}_{a}")))
        .collect();
    let outputs = net.shape().output;
    let output_layout = if outputs == actions {
        format!("a_{name}: one value per action of {name}")
    } else {
        // The joint action, P's most significant (`game::team::joint_index`).
        let mut layout = String::new();
        let mut radix = outputs;
        for a in agents {
            radix /= actions;
            if radix > 1 {
                layout.push_str(&format!("{radix} * a_{a} + "));
            } else {
                layout.push_str(&format!("a_{a}"));
            }
        }
        layout
    };
    let lower = name.to_ascii_lowercase();
    NetworkMeaning {
        network: name.to_owned(),
        input: if robots_seen == agents.len() {
            "obs_p".to_owned()
        } else {
            format!("obs_{lower}")
        },
        output: format!("q_{lower}"),
        observation,
        output_layout,
    }
}

/// What a network of a user's task reads and writes: its inputs are the values its agent
/// observes (P's: its own, then each follower's, where it sees them), named
/// `{agent}[index]`; its outputs one per action, or per joint action (P's most significant).
pub fn meaning_of_task(
    name: &str,
    net: &Mlp,
    agents: &[crate::env::RecordedAgent],
) -> NetworkMeaning {
    let agent = agents.iter().find(|a| a.role == name).unwrap_or(&agents[0]);
    let inputs = net.shape().input;
    // P's input, where it sees every agent, is its own values then each follower's.
    let follower_sizes: usize = agents[1..].iter().map(|a| a.observation_size).sum();
    let own_p = agents[0].observation_size.saturating_sub(follower_sizes);
    let sees_all = agent.role == agents[0].role && inputs == own_p + follower_sizes && own_p > 0;
    let observation: Vec<String> = if sees_all {
        let mut cols: Vec<String> = (0..own_p)
            .map(|j| format!("{}[{j}]", agents[0].name))
            .collect();
        for a in &agents[1..] {
            cols.extend((0..a.observation_size).map(|j| format!("{}[{j}]", a.name)));
        }
        cols
    } else {
        (0..inputs)
            .map(|j| format!("{}[{j}]", agent.name))
            .collect()
    };
    let outputs = net.shape().output;
    let output_layout = if outputs == agent.action_count && agent.role != "C" {
        format!("a_{name}: one value per action of {}", agent.name)
    } else {
        // The joint action, P's most significant (`game::team::joint_index`).
        let mut radix = outputs;
        let terms: Vec<String> = agents
            .iter()
            .map(|a| {
                radix /= a.action_count.max(1);
                if radix > 1 {
                    format!("{radix} * a_{}", a.role)
                } else {
                    format!("a_{}", a.role)
                }
            })
            .collect();
        terms.join(" + ")
    };
    let lower = name.to_ascii_lowercase();
    NetworkMeaning {
        network: name.to_owned(),
        input: format!("obs_{lower}"),
        output: format!("q_{lower}"),
        observation,
        output_layout,
    }
}

/// The ONNX model of one network.
pub fn model(net: &Mlp, meaning: &NetworkMeaning, metadata: &BTreeMap<String, String>) -> Vec<u8> {
    let shape = net.shape();
    let logical = net.logical_params();
    let (w1t, rest) = logical.split_at(shape.input * shape.hidden);
    let (b1, rest) = rest.split_at(shape.hidden);
    let (w2, b2) = rest.split_at(shape.output * shape.hidden);
    // fc1.weight is `hidden x input` (PyTorch's nn.Linear), the transpose of the stored W1ᵀ.
    let mut w1 = vec![0.0f32; w1t.len()];
    for i in 0..shape.input {
        for h in 0..shape.hidden {
            w1[h * shape.input + i] = w1t[i * shape.hidden + h];
        }
    }
    let mut initializer = vec![
        tensor("fc1.weight", &[shape.hidden, shape.input], &w1),
        tensor("fc1.bias", &[shape.hidden], b1),
        tensor("fc2.weight", &[shape.output, shape.hidden], w2),
        tensor("fc2.bias", &[shape.output], b2),
    ];
    let mut node = Vec::new();
    let mut x = meaning.input.clone();
    if let Some(scale) = net.input_scale() {
        initializer.push(tensor("input_scale", &[shape.input], scale));
        node.push(op(
            "Mul",
            "scale_inputs",
            &[&x, "input_scale"],
            "scaled",
            vec![],
        ));
        x = "scaled".to_owned();
    }
    let trans_b = || {
        vec![proto::AttributeProto {
            name: "transB".into(),
            i: 1,
            r#type: proto::ATTRIBUTE_INT,
        }]
    };
    node.push(op(
        "Gemm",
        "fc1",
        &[&x, "fc1.weight", "fc1.bias"],
        "pre_activation",
        trans_b(),
    ));
    node.push(op("Tanh", "act", &["pre_activation"], "hidden", vec![]));
    node.push(op(
        "Gemm",
        "fc2",
        &["hidden", "fc2.weight", "fc2.bias"],
        &meaning.output,
        trans_b(),
    ));
    let graph = proto::GraphProto {
        node,
        name: format!("slicc_{}", meaning.network),
        initializer,
        doc_string: format!(
            "Q-network {} of a slicc run: inputs ({}), outputs indexed {}",
            meaning.network,
            meaning.observation.join(", "),
            meaning.output_layout
        ),
        input: vec![value(&meaning.input, shape.input)],
        output: vec![value(&meaning.output, shape.output)],
    };
    let mut props: BTreeMap<String, String> = metadata.clone();
    props.insert("network".into(), meaning.network.clone());
    props.insert("observation".into(), meaning.observation.join(","));
    props.insert("output_layout".into(), meaning.output_layout.clone());
    proto::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![proto::OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        producer_name: "slicc".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: "A Q-network of Stackelberg Learning in Cooperative Control (slicc)".into(),
        graph: Some(graph),
        metadata_props: props
            .into_iter()
            .map(|(key, value)| proto::StringStringEntryProto { key, value })
            .collect(),
    }
    .encode_to_vec()
}

/// Writes one model per network of `learner` (a run of `config`) into `dir` as
/// `{network}.onnx`, atomically; returns the files written.
pub fn export(
    config: &RunConfig,
    learner: &dyn Learner,
    dir: &Path,
) -> Result<Vec<PathBuf>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    if !config.task.is_transport() {
        return export_task(config, learner, dir);
    }
    let actions = config.env.actions;
    let n = actions.count();
    let metadata = BTreeMap::from([
        ("learner".to_owned(), learner.kind().name().to_owned()),
        ("followers".to_owned(), config.env.followers.to_string()),
        (
            "action_names".to_owned(),
            (0..n)
                .map(|k| actions.name(k))
                .collect::<Vec<_>>()
                .join(","),
        ),
        ("reward".to_owned(), config.env.reward.name().to_owned()),
        ("seed".to_owned(), config.seed.to_string()),
    ]);
    let mut written = Vec::new();
    for (name, net) in learner.networks() {
        let m = meaning(name, net, config.env.followers, n);
        let path = dir.join(format!("{name}.onnx"));
        crate::fsio::write_atomic(&path, &model(net, &m, &metadata)).map_err(|source| {
            ExportError::Io {
                path: path.display().to_string(),
                source,
            }
        })?;
        written.push(path);
    }
    Ok(written)
}

/// [`export`] for a run of a user's task: the meanings from the agents the run recorded.
fn export_task(
    config: &RunConfig,
    learner: &dyn Learner,
    dir: &Path,
) -> Result<Vec<PathBuf>, ExportError> {
    let agents = &config.task.agents;
    let metadata = BTreeMap::from([
        ("learner".to_owned(), learner.kind().name().to_owned()),
        ("task".to_owned(), config.task.name.clone()),
        (
            "agents".to_owned(),
            agents
                .iter()
                .map(|a| format!("{}={}", a.role, a.name))
                .collect::<Vec<_>>()
                .join(","),
        ),
        ("seed".to_owned(), config.seed.to_string()),
    ]);
    let mut written = Vec::new();
    for (name, net) in learner.networks() {
        let m = meaning_of_task(name, net, agents);
        let path = dir.join(format!("{name}.onnx"));
        crate::fsio::write_atomic(&path, &model(net, &m, &metadata)).map_err(|source| {
            ExportError::Io {
                path: path.display().to_string(),
                source,
            }
        })?;
        written.push(path);
    }
    Ok(written)
}

fn tensor(name: &str, dims: &[usize], values: &[f32]) -> proto::TensorProto {
    proto::TensorProto {
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: proto::ELEM_FLOAT,
        name: name.into(),
        raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
    }
}

fn op(
    op_type: &str,
    name: &str,
    inputs: &[&str],
    output: &str,
    attribute: Vec<proto::AttributeProto>,
) -> proto::NodeProto {
    proto::NodeProto {
        input: inputs.iter().map(|s| (*s).to_owned()).collect(),
        output: vec![output.to_owned()],
        name: name.into(),
        op_type: op_type.into(),
        attribute,
    }
}

/// A float tensor `[batch, width]` with a dynamic batch dimension.
fn value(name: &str, width: usize) -> proto::ValueInfoProto {
    let dim = |d: proto::Dim| proto::Dimension { value: Some(d) };
    proto::ValueInfoProto {
        name: name.into(),
        r#type: Some(proto::TypeProto {
            tensor_type: Some(proto::TensorType {
                elem_type: proto::ELEM_FLOAT,
                shape: Some(proto::TensorShapeProto {
                    dim: vec![
                        dim(proto::Dim::Param("batch".into())),
                        dim(proto::Dim::Value(width as i64)),
                    ],
                }),
            }),
        }),
    }
}

/// The part of `onnx.proto` (ONNX's schema, field numbers as there) these models use.
pub mod proto {
    /// `TensorProto.DataType.FLOAT`.
    pub const ELEM_FLOAT: i32 = 1;
    /// `AttributeProto.AttributeType.INT`.
    pub const ATTRIBUTE_INT: i32 = 2;

    /// `onnx.ModelProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ModelProto {
        /// The IR version.
        #[prost(int64, tag = "1")]
        pub ir_version: i64,
        /// The operator sets the graph uses.
        #[prost(message, repeated, tag = "8")]
        pub opset_import: Vec<OperatorSetIdProto>,
        /// Who wrote the model.
        #[prost(string, tag = "2")]
        pub producer_name: String,
        /// Its version.
        #[prost(string, tag = "3")]
        pub producer_version: String,
        /// What the model is.
        #[prost(string, tag = "6")]
        pub doc_string: String,
        /// The computation.
        #[prost(message, optional, tag = "7")]
        pub graph: Option<GraphProto>,
        /// Key-value metadata (onnxruntime: `session.get_modelmeta().custom_metadata_map`).
        #[prost(message, repeated, tag = "14")]
        pub metadata_props: Vec<StringStringEntryProto>,
    }

    /// `onnx.OperatorSetIdProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct OperatorSetIdProto {
        /// Empty for the default ONNX operators.
        #[prost(string, tag = "1")]
        pub domain: String,
        /// The opset version.
        #[prost(int64, tag = "2")]
        pub version: i64,
    }

    /// `onnx.StringStringEntryProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct StringStringEntryProto {
        /// The key.
        #[prost(string, tag = "1")]
        pub key: String,
        /// The value.
        #[prost(string, tag = "2")]
        pub value: String,
    }

    /// `onnx.GraphProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct GraphProto {
        /// The nodes, in topological order.
        #[prost(message, repeated, tag = "1")]
        pub node: Vec<NodeProto>,
        /// The graph's name.
        #[prost(string, tag = "2")]
        pub name: String,
        /// The weights.
        #[prost(message, repeated, tag = "5")]
        pub initializer: Vec<TensorProto>,
        /// What the graph computes.
        #[prost(string, tag = "10")]
        pub doc_string: String,
        /// The graph's inputs.
        #[prost(message, repeated, tag = "11")]
        pub input: Vec<ValueInfoProto>,
        /// The graph's outputs.
        #[prost(message, repeated, tag = "12")]
        pub output: Vec<ValueInfoProto>,
    }

    /// `onnx.NodeProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct NodeProto {
        /// Input value names.
        #[prost(string, repeated, tag = "1")]
        pub input: Vec<String>,
        /// Output value names.
        #[prost(string, repeated, tag = "2")]
        pub output: Vec<String>,
        /// The node's name.
        #[prost(string, tag = "3")]
        pub name: String,
        /// The operator.
        #[prost(string, tag = "4")]
        pub op_type: String,
        /// The operator's attributes.
        #[prost(message, repeated, tag = "5")]
        pub attribute: Vec<AttributeProto>,
    }

    /// `onnx.AttributeProto` (integer attributes only).
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct AttributeProto {
        /// The attribute's name.
        #[prost(string, tag = "1")]
        pub name: String,
        /// Its integer value.
        #[prost(int64, tag = "3")]
        pub i: i64,
        /// Which value field is set ([`ATTRIBUTE_INT`]).
        #[prost(int32, tag = "20")]
        pub r#type: i32,
    }

    /// `onnx.TensorProto` (little-endian raw data).
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorProto {
        /// The shape.
        #[prost(int64, repeated, tag = "1")]
        pub dims: Vec<i64>,
        /// The element type ([`ELEM_FLOAT`]).
        #[prost(int32, tag = "2")]
        pub data_type: i32,
        /// The tensor's name.
        #[prost(string, tag = "8")]
        pub name: String,
        /// The values, row-major, little-endian.
        #[prost(bytes = "vec", tag = "9")]
        pub raw_data: Vec<u8>,
    }

    /// `onnx.ValueInfoProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct ValueInfoProto {
        /// The value's name.
        #[prost(string, tag = "1")]
        pub name: String,
        /// Its type.
        #[prost(message, optional, tag = "2")]
        pub r#type: Option<TypeProto>,
    }

    /// `onnx.TypeProto` (tensors only).
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TypeProto {
        /// A tensor type.
        #[prost(message, optional, tag = "1")]
        pub tensor_type: Option<TensorType>,
    }

    /// `onnx.TypeProto.Tensor`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorType {
        /// The element type.
        #[prost(int32, tag = "1")]
        pub elem_type: i32,
        /// The shape.
        #[prost(message, optional, tag = "2")]
        pub shape: Option<TensorShapeProto>,
    }

    /// `onnx.TensorShapeProto`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct TensorShapeProto {
        /// The dimensions.
        #[prost(message, repeated, tag = "1")]
        pub dim: Vec<Dimension>,
    }

    /// `onnx.TensorShapeProto.Dimension`.
    #[derive(Clone, PartialEq, prost::Message)]
    pub struct Dimension {
        /// A fixed size or a named (dynamic) one.
        #[prost(oneof = "Dim", tags = "1, 2")]
        pub value: Option<Dim>,
    }

    /// A dimension's value.
    #[derive(Clone, PartialEq, prost::Oneof)]
    pub enum Dim {
        /// A fixed size.
        #[prost(int64, tag = "1")]
        Value(i64),
        /// A named, dynamic size.
        #[prost(string, tag = "2")]
        Param(String),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::LearnerKind;

    #[test]
    fn a_model_decodes_back_to_the_network_it_was_written_from() {
        let mut config = RunConfig::default();
        config.learn.hidden = 16;
        let agents = crate::env::task::agent_specs(&config.env);
        let learner = crate::learn::build(LearnerKind::Slicc, &config.learn, &agents, 3);
        let nets = learner.networks();
        let (name, p) = nets[0];
        let m = meaning(name, p, 1, 9);
        assert_eq!(m.input, "obs_p");
        assert_eq!(m.output_layout, "9 * a_P + a_I");
        assert_eq!(m.observation.len(), 8);
        let bytes = model(p, &m, &BTreeMap::new());
        let decoded = proto::ModelProto::decode(&bytes[..]).expect("valid protobuf");
        let graph = decoded.graph.expect("a graph");
        let ops: Vec<&str> = graph.node.iter().map(|n| n.op_type.as_str()).collect();
        let expect_ops: &[&str] = if p.input_scale().is_some() {
            &["Mul", "Gemm", "Tanh", "Gemm"]
        } else {
            &["Gemm", "Tanh", "Gemm"]
        };
        assert_eq!(ops, expect_ops);
        // fc1.weight[h][i] is W1ᵀ[i][h]: the logical layout transposed.
        let w = &graph.initializer[0];
        assert_eq!(w.dims, [16, 8]);
        let logical = p.logical_params();
        let at = |h: usize, i: usize| {
            let k = 4 * (h * 8 + i);
            f32::from_le_bytes(w.raw_data[k..k + 4].try_into().unwrap())
        };
        assert_eq!(at(3, 5), logical[5 * 16 + 3]);
        assert_eq!(at(15, 0), logical[15]);
        let i_net = nets[1].1;
        let mi = meaning(nets[1].0, i_net, 1, 9);
        assert_eq!((mi.input.as_str(), mi.output.as_str()), ("obs_i", "q_i"));
        assert_eq!(mi.observation, ["x_I", "y_I", "theta_I", "v_I"]);
    }

    #[test]
    fn names_and_layouts_say_what_each_learners_networks_compute() {
        let mut config = RunConfig::default();
        config.learn.hidden = 8;
        let agents = crate::env::task::agent_specs(&config.env);
        let central = crate::learn::build(LearnerKind::Centralized, &config.learn, &agents, 1);
        let (name, net) = central.networks()[0];
        let m = meaning(name, net, 1, 9);
        assert_eq!((m.input.as_str(), m.output.as_str()), ("obs_p", "q_c"));
        assert_eq!(m.output_layout, "9 * a_P + a_I");
        // Two followers: P's 729 outputs, P's action most significant (game::team).
        config.env.followers = 2;
        let agents = crate::env::task::agent_specs(&config.env);
        let team = crate::learn::build(LearnerKind::Slicc, &config.learn, &agents, 1);
        let nets = team.networks();
        let p = meaning(nets[0].0, nets[0].1, 2, 9);
        assert_eq!(p.output_layout, "81 * a_P + 9 * a_I1 + a_I2");
        assert_eq!(p.observation.len(), 12);
        let i2 = meaning(nets[2].0, nets[2].1, 2, 9);
        assert_eq!((i2.input.as_str(), i2.output.as_str()), ("obs_i2", "q_i2"));
        assert_eq!(i2.observation[0], "x_I2");
        assert_eq!(i2.output_layout, "a_I2: one value per action of I2");
    }
}
