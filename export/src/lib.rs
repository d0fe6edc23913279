//! `export`: a trained Q-network (its [`NetworkLayout`] and flat parameters, as the
//! learner publishes them) in the formats RL users load models with.
//!
//! - [`safetensors`]: each layer's weight and bias with PyTorch's `nn.Linear` names and
//!   shapes (weight `[out, in]`), so a plain network loads into
//!   `torch.nn.Sequential(Linear, ReLU, …, Linear)`; a duelling one has `trunk.0.*`,
//!   `value.K.*` and `advantage.K.*`. The input scaling and the layout are in the metadata.
//! - [`onnx`]: the whole network, input scaling included, as a standard ONNX graph
//!   (opset 13: Sub, Mul, Gemm, Relu; ReduceMean, Sub and Add for the duelling
//!   combination; Gather, Max, Min, Abs and Add for a one-hot input), its messages
//!   declared here with `prost`'s derive (field numbers of `onnx/onnx.proto`).

use std::collections::HashMap;

use anyhow::{Context, bail};
use prost::Message;
use protocol::NetworkLayout;

/// One linear layer's parameters, as the layout lays them out.
struct Linear<'a> {
    inputs: usize,
    outputs: usize,
    /// `inputs × outputs`, row-major (the weights from input 0 first).
    weight: &'a [f32],
    bias: &'a [f32],
}

impl Linear<'_> {
    /// The weight as PyTorch's `nn.Linear` holds it: `outputs × inputs`, row-major.
    fn weight_out_in(&self) -> Vec<f32> {
        let mut transposed = vec![0.0; self.weight.len()];
        for i in 0..self.inputs {
            for o in 0..self.outputs {
                transposed[o * self.inputs + i] = self.weight[i * self.outputs + o];
            }
        }
        transposed
    }
}

/// The layers of `parameters` read as `layout` says.
fn layers<'a>(layout: &NetworkLayout, parameters: &'a [f32]) -> anyhow::Result<Vec<Linear<'a>>> {
    layout.check().map_err(anyhow::Error::msg)?;
    if parameters.len() != layout.parameter_count() {
        bail!("{} parameters, the layout has {}", parameters.len(), layout.parameter_count());
    }
    let mut rest = parameters;
    Ok(layout
        .linear_layers()
        .into_iter()
        .map(|(inputs, outputs)| {
            let (weight, after) = rest.split_at(inputs * outputs);
            let (bias, after) = after.split_at(outputs);
            rest = after;
            Linear { inputs, outputs, weight, bias }
        })
        .collect())
}

/// The PyTorch module name of each layer: `K` of a `Sequential` for a plain network
/// (Linear at even indices, ReLU between), `trunk.0`, `value.K`, `advantage.K` for a
/// duelling one.
fn torch_names(layout: &NetworkLayout) -> Vec<String> {
    let streams = layout.hidden.len();
    if layout.dueling {
        std::iter::once("trunk.0".to_owned())
            .chain((0..streams).map(|k| format!("value.{}", 2 * k)))
            .chain((0..streams).map(|k| format!("advantage.{}", 2 * k)))
            .collect()
    } else {
        (0..=streams).map(|k| (2 * k).to_string()).collect()
    }
}

fn little_endian(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The network as a safetensors file; `metadata` is added to the layout's own
/// (`inputs`, `hidden`, `actions`, `dueling`, `input_offset`, `input_scale`, `one_hot`,
/// as JSON; `one_hot` is `null` or `{"input": K, "count": N, "keep_value": B}`: observation
/// value K read as N indicators of the values 1..=N, clamped, in its place, or after its
/// scaled value where B is true).
///
/// # Errors
/// If `parameters` do not fit `layout`.
pub fn safetensors(
    layout: &NetworkLayout,
    parameters: &[f32],
    metadata: &[(&str, String)],
) -> anyhow::Result<Vec<u8>> {
    let layers = layers(layout, parameters)?;
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (layer, name) in layers.iter().zip(torch_names(layout)) {
        tensors.push((
            format!("{name}.weight"),
            vec![layer.outputs, layer.inputs],
            little_endian(&layer.weight_out_in()),
        ));
        tensors.push((format!("{name}.bias"), vec![layer.outputs], little_endian(layer.bias)));
    }
    let views = tensors
        .iter()
        .map(|(name, shape, bytes)| {
            let view = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), bytes)?;
            Ok((name.clone(), view))
        })
        .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()
        .context("laying out the tensors")?;
    let json = |value: serde_json::Value| value.to_string();
    let mut info: HashMap<String, String> = HashMap::from([
        ("format".to_owned(), "rlshape Q-network 1".to_owned()),
        ("inputs".to_owned(), layout.inputs.to_string()),
        ("hidden".to_owned(), json(serde_json::json!(layout.hidden))),
        ("actions".to_owned(), layout.actions.to_string()),
        ("dueling".to_owned(), layout.dueling.to_string()),
        ("input_offset".to_owned(), json(serde_json::json!(layout.input_offset))),
        ("input_scale".to_owned(), json(serde_json::json!(layout.input_scale))),
        ("one_hot".to_owned(), json(serde_json::json!(layout.one_hot))),
    ]);
    info.extend(metadata.iter().map(|(key, value)| ((*key).to_owned(), value.clone())));
    safetensors::serialize(views, Some(info)).context("writing safetensors")
}

/// ONNX's `ModelProto`, the fields used.
#[derive(Clone, PartialEq, Message)]
struct ModelProto {
    #[prost(int64, tag = "1")]
    ir_version: i64,
    #[prost(string, tag = "2")]
    producer_name: String,
    #[prost(string, tag = "6")]
    doc_string: String,
    #[prost(message, optional, tag = "7")]
    graph: Option<GraphProto>,
    #[prost(message, repeated, tag = "8")]
    opset_import: Vec<OperatorSetIdProto>,
    #[prost(message, repeated, tag = "14")]
    metadata_props: Vec<StringStringEntryProto>,
}

#[derive(Clone, PartialEq, Message)]
struct OperatorSetIdProto {
    #[prost(string, tag = "1")]
    domain: String,
    #[prost(int64, tag = "2")]
    version: i64,
}

#[derive(Clone, PartialEq, Message)]
struct StringStringEntryProto {
    #[prost(string, tag = "1")]
    key: String,
    #[prost(string, tag = "2")]
    value: String,
}

#[derive(Clone, PartialEq, Message)]
struct GraphProto {
    #[prost(message, repeated, tag = "1")]
    node: Vec<NodeProto>,
    #[prost(string, tag = "2")]
    name: String,
    #[prost(message, repeated, tag = "5")]
    initializer: Vec<TensorProto>,
    #[prost(message, repeated, tag = "11")]
    input: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "12")]
    output: Vec<ValueInfoProto>,
}

#[derive(Clone, PartialEq, Message)]
struct NodeProto {
    #[prost(string, repeated, tag = "1")]
    input: Vec<String>,
    #[prost(string, repeated, tag = "2")]
    output: Vec<String>,
    #[prost(string, tag = "3")]
    name: String,
    #[prost(string, tag = "4")]
    op_type: String,
    #[prost(message, repeated, tag = "5")]
    attribute: Vec<AttributeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct AttributeProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(int64, tag = "3")]
    i: i64,
    #[prost(int64, repeated, tag = "8")]
    ints: Vec<i64>,
    /// `AttributeType`: 2 INT, 7 INTS.
    #[prost(int32, tag = "20")]
    r#type: i32,
}

/// `TensorProto.DataType.FLOAT`.
const FLOAT: i32 = 1;
const INT64: i32 = 7;

#[derive(Clone, PartialEq, Message)]
struct TensorProto {
    #[prost(int64, repeated, tag = "1")]
    dims: Vec<i64>,
    #[prost(int32, tag = "2")]
    data_type: i32,
    #[prost(string, tag = "8")]
    name: String,
    #[prost(bytes = "vec", tag = "9")]
    raw_data: Vec<u8>,
}

#[derive(Clone, PartialEq, Message)]
struct ValueInfoProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(message, optional, tag = "2")]
    r#type: Option<TypeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TypeProto {
    #[prost(message, optional, tag = "1")]
    tensor_type: Option<TensorTypeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TensorTypeProto {
    #[prost(int32, tag = "1")]
    elem_type: i32,
    #[prost(message, optional, tag = "2")]
    shape: Option<TensorShapeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TensorShapeProto {
    #[prost(message, repeated, tag = "1")]
    dim: Vec<Dimension>,
}

#[derive(Clone, PartialEq, Message)]
struct Dimension {
    #[prost(int64, optional, tag = "1")]
    dim_value: Option<i64>,
    #[prost(string, optional, tag = "2")]
    dim_param: Option<String>,
}

/// The input and output names of the ONNX graph.
pub const ONNX_INPUT: &str = "observation";
/// See [`ONNX_INPUT`].
pub const ONNX_OUTPUT: &str = "q_values";

/// A float matrix `[batch, width]` with a symbolic batch.
fn batch_of(name: &str, width: usize) -> ValueInfoProto {
    let dims = vec![
        Dimension { dim_value: None, dim_param: Some("batch".to_owned()) },
        Dimension { dim_value: Some(width as i64), dim_param: None },
    ];
    ValueInfoProto {
        name: name.to_owned(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto { dim: dims }),
            }),
        }),
    }
}

/// The graph being built: its nodes and constants.
#[derive(Default)]
struct Builder {
    nodes: Vec<NodeProto>,
    initializer: Vec<TensorProto>,
}

impl Builder {
    fn constant(&mut self, name: &str, dims: &[usize], values: &[f32]) -> String {
        self.initializer.push(TensorProto {
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type: FLOAT,
            name: name.to_owned(),
            raw_data: little_endian(values),
        });
        name.to_owned()
    }

    fn indices(&mut self, name: &str, values: &[i64]) -> String {
        self.initializer.push(TensorProto {
            dims: vec![values.len() as i64],
            data_type: INT64,
            name: name.to_owned(),
            raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        });
        name.to_owned()
    }

    /// The first layer's inputs from the observation: `(x - offset) * scale`, or, for a
    /// layout with a one-hot value, each [`protocol::InputColumn`] by its formula (the
    /// observation's values gathered into the columns' places, clamped, shifted and
    /// scaled, then `max(0, 1 - |v|)` kept where a column is an indicator).
    fn encode(&mut self, layout: &NetworkLayout) -> String {
        if layout.one_hot.is_none() {
            let offset = self.constant("input_offset", &[layout.inputs], &layout.input_offset);
            let scale = self.constant("input_scale", &[layout.inputs], &layout.input_scale);
            let centered = self.node("Sub", &[ONNX_INPUT, &offset], "centered", Vec::new());
            return self.node("Mul", &[&centered, &scale], "scaled", Vec::new());
        }
        let columns = layout.encoding();
        let width = [columns.len()];
        let row = |builder: &mut Self, name: &str, f: fn(&protocol::InputColumn) -> f32| {
            let values: Vec<f32> = columns.iter().map(f).collect();
            builder.constant(name, &width, &values)
        };
        let sources: Vec<i64> = columns.iter().map(|c| c.source as i64).collect();
        let sources = self.indices("input_sources", &sources);
        let axis = AttributeProto { name: "axis".to_owned(), i: 1, ints: Vec::new(), r#type: 2 };
        let x = self.node("Gather", &[ONNX_INPUT, &sources], "gathered", vec![axis]);
        let low = row(self, "input_low", |c| c.low);
        let high = row(self, "input_high", |c| c.high);
        let offset = row(self, "input_offset", |c| c.offset);
        let scale = row(self, "input_scale", |c| c.scale);
        let indicator = row(self, "input_indicator", |c| if c.indicator { 1.0 } else { 0.0 });
        let kept = row(self, "input_kept", |c| if c.indicator { 0.0 } else { 1.0 });
        let one = self.constant("one", &[1], &[1.0]);
        let x = self.node("Max", &[&x, &low], "clamped_below", Vec::new());
        let x = self.node("Min", &[&x, &high], "clamped", Vec::new());
        let x = self.node("Sub", &[&x, &offset], "centered", Vec::new());
        let v = self.node("Mul", &[&x, &scale], "read", Vec::new());
        let distance = self.node("Abs", &[&v], "distance", Vec::new());
        let hot = self.node("Sub", &[&one, &distance], "nearness", Vec::new());
        let hot = self.node("Relu", &[&hot], "hot", Vec::new());
        let hot = self.node("Mul", &[&hot, &indicator], "indicators", Vec::new());
        let v = self.node("Mul", &[&v, &kept], "values", Vec::new());
        self.node("Add", &[&v, &hot], "scaled", Vec::new())
    }

    fn node(&mut self, op: &str, inputs: &[&str], output: &str, attribute: Vec<AttributeProto>) -> String {
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|&i| i.to_owned()).collect(),
            output: vec![output.to_owned()],
            name: output.to_owned(),
            op_type: op.to_owned(),
            attribute,
        });
        output.to_owned()
    }

    /// `Gemm` (`x · W + b`, W as the layout holds it, `[in, out]`), then `Relu` unless last.
    fn linear(&mut self, x: &str, layer: &Linear<'_>, name: &str, relu: bool) -> String {
        let weight = self.constant(&format!("{name}.weight"), &[layer.inputs, layer.outputs], layer.weight);
        let bias = self.constant(&format!("{name}.bias"), &[layer.outputs], layer.bias);
        let y = self.node("Gemm", &[x, &weight, &bias], &format!("{name}.out"), Vec::new());
        if relu { self.node("Relu", &[&y], &format!("{name}.relu"), Vec::new()) } else { y }
    }

    /// The layers in turn from `x`, ReLU after all but the last.
    fn chain(&mut self, mut x: String, layers: &[Linear<'_>], names: &[String]) -> String {
        for (k, (layer, name)) in layers.iter().zip(names).enumerate() {
            x = self.linear(&x, layer, name, k + 1 < layers.len());
        }
        x
    }
}

/// The network, input scaling included, as an ONNX model: input `observation`
/// `[batch, inputs]`, output `q_values` `[batch, actions]`.
///
/// # Errors
/// If `parameters` do not fit `layout`.
pub fn onnx(
    layout: &NetworkLayout,
    parameters: &[f32],
    metadata: &[(&str, String)],
) -> anyhow::Result<Vec<u8>> {
    let layers = layers(layout, parameters)?;
    let names = torch_names(layout);
    let mut graph = Builder::default();
    let scaled = graph.encode(layout);
    let q = if layout.dueling {
        let streams = layout.hidden.len();
        let trunk = graph.linear(&scaled, &layers[0], &names[0], true);
        let value = graph.chain(trunk.clone(), &layers[1..=streams], &names[1..=streams]);
        let advantage = graph.chain(trunk, &layers[streams + 1..], &names[streams + 1..]);
        let axes = AttributeProto { name: "axes".to_owned(), i: 0, ints: vec![1], r#type: 7 };
        let keep = AttributeProto { name: "keepdims".to_owned(), i: 1, ints: Vec::new(), r#type: 2 };
        let mean = graph.node("ReduceMean", &[&advantage], "advantage_mean", vec![axes, keep]);
        let centered = graph.node("Sub", &[&advantage, &mean], "advantage_centered", Vec::new());
        graph.node("Add", &[&value, &centered], ONNX_OUTPUT, Vec::new())
    } else {
        let q = graph.chain(scaled, &layers, &names);
        graph.node("Identity", &[&q], ONNX_OUTPUT, Vec::new())
    };
    debug_assert_eq!(q, ONNX_OUTPUT);
    let model = ModelProto {
        // IR version 8 (2021) reads opset 13 everywhere onnxruntime runs.
        ir_version: 8,
        producer_name: "rlshape".to_owned(),
        doc_string: "A DQN-family Q-network: observation -> q_values".to_owned(),
        graph: Some(GraphProto {
            node: graph.nodes,
            name: "q_network".to_owned(),
            initializer: graph.initializer,
            input: vec![batch_of(ONNX_INPUT, layout.inputs)],
            output: vec![batch_of(ONNX_OUTPUT, layout.actions)],
        }),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: 13 }],
        metadata_props: metadata
            .iter()
            .map(|(key, value)| StringStringEntryProto { key: (*key).to_owned(), value: value.clone() })
            .collect(),
    };
    Ok(model.encode_to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(dueling: bool) -> NetworkLayout {
        NetworkLayout::scaled(&[(-1.2, 0.6), (-0.07, 0.07)], vec![4, 3], 3, dueling)
    }

    #[test]
    fn safetensors_holds_torch_shapes_and_transposed_weights() {
        let layout = layout(false);
        let parameters: Vec<f32> = (0..layout.parameter_count()).map(|k| k as f32).collect();
        let bytes = safetensors(&layout, &parameters, &[("env", "mountaincar-v1".to_owned())]).unwrap();
        let file = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        let weight = file.tensor("0.weight").unwrap();
        assert_eq!(weight.shape(), [4, 2]);
        let values: Vec<f32> =
            weight.data().chunks(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
        // Ours is [in, out] row-major: parameter k = in * 4 + out; torch's [out, in].
        assert_eq!(values, [0.0, 4.0, 1.0, 5.0, 2.0, 6.0, 3.0, 7.0]);
        assert_eq!(file.tensor("4.bias").unwrap().shape(), [3]);
        let (_, metadata) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
        let metadata = metadata.metadata().clone().unwrap();
        assert_eq!((metadata["hidden"].as_str(), metadata["env"].as_str()), ("[4,3]", "mountaincar-v1"));
        assert_eq!(
            torch_names(&self::layout(true)),
            ["trunk.0", "value.0", "value.2", "advantage.0", "advantage.2"]
        );
        assert!(safetensors(&layout, &parameters[1..], &[]).unwrap_err().to_string().contains("parameters"));
    }

    #[test]
    fn onnx_decodes_with_the_nodes_of_each_shape() {
        for dueling in [false, true] {
            let layout = layout(dueling);
            let parameters = vec![0.5; layout.parameter_count()];
            let model = ModelProto::decode(onnx(&layout, &parameters, &[]).unwrap().as_slice()).unwrap();
            let graph = model.graph.unwrap();
            let ops: Vec<&str> = graph.node.iter().map(|n| n.op_type.as_str()).collect();
            assert_eq!(ops.iter().filter(|&&op| op == "Gemm").count(), layout.linear_layers().len());
            assert_eq!(ops.contains(&"ReduceMean"), dueling);
            assert_eq!(graph.node.last().unwrap().output, [ONNX_OUTPUT]);
            let stored: usize = graph.initializer.iter().map(|t| t.raw_data.len() / 4).sum();
            assert_eq!(stored, layout.parameter_count() + 2 * layout.inputs);
        }
        let one_hot = NetworkLayout {
            one_hot: Some(protocol::OneHot { input: 1, count: 5, keep_value: false }),
            ..layout(false)
        };
        let parameters = vec![0.5; one_hot.parameter_count()];
        let model = ModelProto::decode(onnx(&one_hot, &parameters, &[]).unwrap().as_slice()).unwrap();
        let graph = model.graph.unwrap();
        let ops: Vec<&str> = graph.node.iter().map(|n| n.op_type.as_str()).collect();
        assert_eq!(&ops[..3], ["Gather", "Max", "Min"]);
        let sources = graph.initializer.iter().find(|t| t.name == "input_sources").unwrap();
        assert_eq!((sources.data_type, sources.dims.as_slice()), (INT64, &[6i64][..]));
        let first = graph.initializer.iter().find(|t| t.name == "0.weight").unwrap();
        assert_eq!(first.dims, [6, 4]);
    }
}
