//! Writing small ONNX models: a `ModelProto` encoded by hand, for the models `mecha10` builds
//! itself ([`super::demo`]).
//!
//! An ONNX file is one protobuf message. The few messages a small float graph needs (a graph
//! of nodes with int-list attributes, float initializers, inputs and outputs of fixed shape)
//! take a field encoder of a few lines, so this needs neither a protobuf code generator nor
//! Python's `onnx` package. The field numbers are those of `onnx.proto` (IR version 8).
//! Reading is not done here: [`super::onnx_file`] checks a file's shape, the vision nodes'
//! backend (tract or onnxruntime) loads it.

/// One protobuf message being written: its fields, in order.
#[derive(Debug, Default)]
struct Message(Vec<u8>);

impl Message {
    fn varint(&mut self, mut value: u64) {
        while value >= 0x80 {
            self.0.push((value as u8 & 0x7f) | 0x80);
            value >>= 7;
        }
        self.0.push(value as u8);
    }

    fn key(&mut self, field: u32, wire_type: u8) {
        self.varint(u64::from(field) << 3 | u64::from(wire_type));
    }

    /// A varint field (int64, int32 and enums alike; negative values as their 64-bit two's
    /// complement, as protobuf does).
    fn int(mut self, field: u32, value: i64) -> Message {
        self.key(field, 0);
        self.varint(value as u64);
        self
    }

    fn bytes(mut self, field: u32, value: &[u8]) -> Message {
        self.key(field, 2);
        self.varint(value.len() as u64);
        self.0.extend_from_slice(value);
        self
    }

    fn string(self, field: u32, value: &str) -> Message {
        self.bytes(field, value.as_bytes())
    }

    fn message(self, field: u32, value: Message) -> Message {
        self.bytes(field, &value.0)
    }

    /// A packed repeated int64 field.
    fn ints(self, field: u32, values: &[i64]) -> Message {
        let mut packed = Message::default();
        for &v in values {
            packed.varint(v as u64);
        }
        self.bytes(field, &packed.0)
    }
}

/// `TensorProto.DataType.FLOAT`.
const FLOAT: i64 = 1;
/// `AttributeProto.AttributeType.INTS`.
const INTS: i64 = 7;

/// A float tensor of a fixed shape: an initializer's value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tensor {
    pub(crate) name: &'static str,
    pub(crate) dims: Vec<i64>,
    /// Row-major, `dims`' product long.
    pub(crate) values: Vec<f32>,
}

impl Tensor {
    fn encode(&self) -> Message {
        let raw: Vec<u8> = self.values.iter().flat_map(|v| v.to_le_bytes()).collect();
        Message::default()
            .ints(1, &self.dims)
            .int(2, FLOAT)
            .string(8, self.name)
            .bytes(9, &raw)
    }
}

/// One operator of the graph, with its int-list attributes (`axes`, ...).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    pub(crate) op_type: &'static str,
    pub(crate) inputs: Vec<&'static str>,
    pub(crate) outputs: Vec<&'static str>,
    pub(crate) int_lists: Vec<(&'static str, Vec<i64>)>,
    /// Int attributes (`keepdims`, ...).
    pub(crate) ints: Vec<(&'static str, i64)>,
}

impl Node {
    fn encode(&self) -> Message {
        let mut m = Message::default();
        for input in &self.inputs {
            m = m.string(1, input);
        }
        for output in &self.outputs {
            m = m.string(2, output);
        }
        m = m.string(4, self.op_type);
        for (name, values) in &self.int_lists {
            let attribute = Message::default()
                .string(1, name)
                .ints(8, values)
                .int(20, INTS);
            m = m.message(5, attribute);
        }
        for (name, value) in &self.ints {
            // `AttributeProto.AttributeType.INT` is 2.
            let attribute = Message::default().string(1, name).int(3, *value).int(20, 2);
            m = m.message(5, attribute);
        }
        m
    }
}

/// A graph input or output: a float tensor of a fixed shape.
fn value_info(name: &str, dims: &[i64]) -> Message {
    let mut shape = Message::default();
    for &d in dims {
        shape = shape.message(1, Message::default().int(1, d));
    }
    let tensor_type = Message::default().int(1, FLOAT).message(2, shape);
    Message::default()
        .string(1, name)
        .message(2, Message::default().message(1, tensor_type))
}

/// A whole model: one graph on the default operator set.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Model {
    pub(crate) graph_name: &'static str,
    /// What the model is, in words: the model's and the graph's `doc_string`.
    pub(crate) doc: String,
    /// `metadata_props`: key and value.
    pub(crate) metadata: Vec<(&'static str, String)>,
    pub(crate) opset: i64,
    pub(crate) nodes: Vec<Node>,
    pub(crate) initializers: Vec<Tensor>,
    pub(crate) input: (&'static str, Vec<i64>),
    pub(crate) output: (&'static str, Vec<i64>),
}

/// ONNX IR version 8 (ONNX 1.10+), which every onnxruntime and tract of the last years reads.
const IR_VERSION: i64 = 8;

impl Model {
    /// The `.onnx` file's bytes.
    pub(crate) fn encode(&self) -> Vec<u8> {
        let mut graph = Message::default();
        for node in &self.nodes {
            graph = graph.message(1, node.encode());
        }
        graph = graph.string(2, self.graph_name);
        for tensor in &self.initializers {
            graph = graph.message(5, tensor.encode());
        }
        graph = graph
            .string(10, &self.doc)
            .message(11, value_info(self.input.0, &self.input.1))
            .message(12, value_info(self.output.0, &self.output.1));
        let mut model = Message::default()
            .int(1, IR_VERSION)
            // No producer_version: the bytes stay the same from one mecha10 to the next, so
            // a demo built by an older one is still known by its hash.
            .string(2, "mecha10")
            .string(6, &self.doc)
            .message(7, graph)
            .message(8, Message::default().string(1, "").int(2, self.opset));
        for (key, value) in &self.metadata {
            model = model.message(14, Message::default().string(1, key).string(2, value));
        }
        model.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_encoded_as_protobuf_does() {
        // The examples of the protobuf encoding guide: 150 in field 1, "testing" in field 2.
        assert_eq!(Message::default().int(1, 150).0, [0x08, 0x96, 0x01]);
        assert_eq!(
            Message::default().string(2, "testing").0,
            [0x12, 0x07, b't', b'e', b's', b't', b'i', b'n', b'g']
        );
        // Packed [3, 270, 86942] in field 4.
        assert_eq!(
            Message::default().ints(4, &[3, 270, 86942]).0,
            [0x22, 0x06, 0x03, 0x8e, 0x02, 0x9e, 0xa7, 0x05]
        );
        // -1 takes ten bytes.
        assert_eq!(Message::default().int(1, -1).0.len(), 11);
    }

    #[test]
    fn a_tensor_holds_its_floats_little_endian() {
        let t = Tensor {
            name: "w",
            dims: vec![2],
            values: vec![1.0, -2.0],
        };
        let mut want = vec![0x0a, 0x01, 0x02, 0x10, 0x01, 0x42, 0x01, b'w', 0x4a, 0x08];
        want.extend(1.0f32.to_le_bytes());
        want.extend((-2.0f32).to_le_bytes());
        assert_eq!(t.encode().0, want);
    }
}
