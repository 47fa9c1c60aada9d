//! A small glTF 2.0 writer for tests and benchmarks: typed arrays into one buffer, accessors with their
//! bounds, and the document written as `.glb` or as `.gltf` with the buffer in a data URI or a file.

use serde_json::{Value, json};

/// The binary buffer and the accessors being built; the caller writes the rest of the document.
#[derive(Default)]
pub struct GltfWriter {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

const FLOAT: u32 = 5126;
const U16: u32 = 5123;
const U32: u32 = 5125;

fn components(kind: &str) -> usize {
    match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        other => panic!("unknown accessor type {other}"),
    }
}

impl GltfWriter {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() }));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// An accessor of `f32` values of `kind` (`SCALAR`, `VEC3`, …), with its min and max; its index.
    pub fn floats(&mut self, data: &[f32], kind: &str) -> usize {
        let n = components(kind);
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let mut min = vec![f32::INFINITY; n];
        let mut max = vec![f32::NEG_INFINITY; n];
        for item in data.chunks(n) {
            for (k, &x) in item.iter().enumerate() {
                min[k] = min[k].min(x);
                max[k] = max[k].max(x);
            }
        }
        self.accessors.push(json!({
            "bufferView": view, "componentType": FLOAT, "count": data.len() / n, "type": kind, "min": min, "max": max
        }));
        self.accessors.len() - 1
    }

    /// An accessor of `u16` values (joints: `VEC4`).
    pub fn u16s(&mut self, data: &[u16], kind: &str) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let count = data.len() / components(kind);
        self.accessors
            .push(json!({ "bufferView": view, "componentType": U16, "count": count, "type": kind }));
        self.accessors.len() - 1
    }

    /// An accessor of `u32` indices.
    pub fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors
            .push(json!({ "bufferView": view, "componentType": U32, "count": data.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }

    /// The whole document: `doc` (scenes, nodes, meshes, skins, animations) with the asset, buffer,
    /// views and accessors added; `uri` is the buffer's URI (`None` for a `.glb`'s binary chunk).
    fn document(&self, mut doc: Value, uri: Option<String>) -> Value {
        doc["asset"] = json!({ "version": "2.0", "generator": "hollowface tests" });
        let mut buffer = json!({ "byteLength": self.bin.len() });
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        doc["buffers"] = json!([buffer]);
        doc["bufferViews"] = json!(self.views);
        doc["accessors"] = json!(self.accessors);
        doc
    }

    /// A `.glb` file.
    pub fn glb(&self, doc: Value) -> Vec<u8> {
        let mut json = serde_json::to_vec(&self.document(doc, None)).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }

    /// A `.gltf` file whose buffer is a base64 data URI.
    pub fn gltf_embedded(&self, doc: Value) -> String {
        use base64::Engine;
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        );
        serde_json::to_string_pretty(&self.document(doc, Some(uri))).unwrap()
    }

    /// A `.gltf` file whose buffer is the file `bin_name` beside it, and that file's bytes.
    pub fn gltf_with_file(&self, doc: Value, bin_name: &str) -> (String, Vec<u8>) {
        let text = serde_json::to_string_pretty(&self.document(doc, Some(bin_name.to_string()))).unwrap();
        (text, self.bin.clone())
    }
}
