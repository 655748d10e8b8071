#!/usr/bin/env node
// Runs ONNX models with onnxruntime (CPU) on inputs given as raw little-endian arrays and writes
// every output the same way, for the C++ tests that check our native XFeat post-processing and
// LighterGlue against the models themselves (src/perception/test/xfeat_reference_test.cc,
// docs/learned-matcher.md). Test tooling only.
//
// Usage: node run_onnx.js JOB.json
// JOB.json: { "runs": [ { "model": "/path/model.onnx", "prefix": "backbone_",
//               "inputs": { "input": { "file": "in.bin", "dims": [1, 3, 640, 640],
//                                      "type": "float32" } },
//               "extra_outputs": ["/net/some/intermediate_output_0"] } ] }
// Files are relative to JOB.json's folder. For each run it writes <prefix>outputs.json:
//   { "outputs": { name: { "file": ..., "dims": [...], "type": "float32" | "int64" } },
//     "run_ms": wall time of session.run }
// and one .bin per output. "extra_outputs" names intermediate values to expose as outputs (added
// to the graph's output list in the protobuf before the session is created).
'use strict';

const fs = require('fs');
const path = require('path');
const ort = require('onnxruntime-node');

// --- Minimal protobuf editing: append ValueInfoProto{name} entries to ModelProto.graph.output.
function encodeVarint(n) {
  const out = [];
  let v = BigInt(n);
  do {
    let byte = Number(v & 0x7fn);
    v >>= 7n;
    if (v) byte |= 0x80;
    out.push(byte);
  } while (v);
  return Buffer.from(out);
}

function decodeVarint(buf, pos) {
  let result = 0n;
  let shift = 0n;
  for (;;) {
    if (pos.i >= buf.length) throw new Error('truncated varint');
    const b = buf[pos.i++];
    result |= BigInt(b & 0x7f) << shift;
    shift += 7n;
    if (!(b & 0x80)) return Number(result);
  }
}

function lengthDelimited(fieldNumber, payload) {
  return Buffer.concat([encodeVarint((fieldNumber << 3) | 2), encodeVarint(payload.length), payload]);
}

function addGraphOutputs(model, names) {
  if (!names || names.length === 0) return model;
  const parts = [];
  const pos = { i: 0 };
  while (pos.i < model.length) {
    const start = pos.i;
    const key = decodeVarint(model, pos);
    const field = key >> 3;
    const wire = key & 7;
    if (wire === 0) {
      decodeVarint(model, pos);
    } else if (wire === 1) {
      pos.i += 8;
    } else if (wire === 5) {
      pos.i += 4;
    } else if (wire === 2) {
      const length = decodeVarint(model, pos);
      const payloadStart = pos.i;
      pos.i += length;
      if (field === 7) {  // ModelProto.graph
        const extra = names.map((n) => lengthDelimited(12, lengthDelimited(1, Buffer.from(n))));
        parts.push(lengthDelimited(7, Buffer.concat([model.subarray(payloadStart, pos.i), ...extra])));
        continue;
      }
    } else {
      throw new Error('unsupported wire type ' + wire);
    }
    parts.push(model.subarray(start, pos.i));
  }
  return Buffer.concat(parts);
}

// --- Tensors <-> files.
function readInput(dir, spec) {
  const bytes = fs.readFileSync(path.join(dir, spec.file));
  const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  if (spec.type === 'float32') return new ort.Tensor('float32', new Float32Array(ab), spec.dims);
  if (spec.type === 'int64') return new ort.Tensor('int64', new BigInt64Array(ab), spec.dims);
  throw new Error('unsupported input type ' + spec.type);
}

function safeName(name) {
  return name.replace(/[^A-Za-z0-9_.-]/g, '_');
}

async function main() {
  if (process.argv.length !== 3) {
    console.error('usage: node run_onnx.js JOB.json');
    process.exit(2);
  }
  const jobPath = process.argv[2];
  const dir = path.dirname(jobPath);
  const job = JSON.parse(fs.readFileSync(jobPath, 'utf8'));
  for (const run of job.runs) {
    const model = addGraphOutputs(fs.readFileSync(run.model), run.extra_outputs);
    const options = { intraOpNumThreads: 1, interOpNumThreads: 1, executionProviders: ['cpu'] };
    const session = await ort.InferenceSession.create(model, options);
    const feeds = {};
    for (const [name, spec] of Object.entries(run.inputs)) feeds[name] = readInput(dir, spec);
    const t0 = process.hrtime.bigint();
    const results = await session.run(feeds);
    const runMs = Number(process.hrtime.bigint() - t0) / 1e6;
    const manifest = { outputs: {}, run_ms: runMs };
    for (const name of session.outputNames) {
      const t = results[name];
      const file = (run.prefix || '') + safeName(name) + '.bin';
      fs.writeFileSync(path.join(dir, file), Buffer.from(t.data.buffer, t.data.byteOffset, t.data.byteLength));
      manifest.outputs[name] = { file, dims: t.dims, type: t.type };
    }
    fs.writeFileSync(path.join(dir, (run.prefix || '') + 'outputs.json'), JSON.stringify(manifest, null, 1));
  }
}

main().catch((e) => {
  console.error('run_onnx.js: ' + (e && e.stack ? e.stack : e));
  process.exit(1);
});
