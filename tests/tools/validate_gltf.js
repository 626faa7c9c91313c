#!/usr/bin/env node
// Validate glTF 2.0 assets (.gltf / .glb) with the Khronos glTF validator.
//
//   node validate_gltf.js FILE [FILE...]
//
// Prints one JSON line per file on stdout:
//   {"file":"...","errors":N,"warnings":N,"error_codes":{"CODE":count,...},
//    "warning_codes":{"CODE":count,...}}
// External resources (buffers, images) are read from disk relative to the
// file being validated.
//
// Exit status: 0 when every file could be read and validated (even if the
// reports contain errors), 2 when a file could not be read or the validator
// could not run on it (a {"file":...,"failure":"..."} line is printed for it
// and the remaining files are still processed), 1 on bad usage.
// Run ./setup.sh first to install the validator into node_modules/.
'use strict';

const fs = require('fs');
const path = require('path');

let validator;
try {
  validator = require('gltf-validator');
} catch (e) {
  process.stderr.write('validate_gltf.js: cannot load gltf-validator (run tests/tools/setup.sh): ' +
                       e.message + '\n');
  process.exit(2);
}

function countCodes(messages, severity) {
  const counts = {};
  for (const m of messages) {
    if (m.severity === severity) counts[m.code] = (counts[m.code] || 0) + 1;
  }
  const sorted = {};
  for (const k of Object.keys(counts).sort()) sorted[k] = counts[k];
  return sorted;
}

async function validateFile(file) {
  const full = path.resolve(file);
  const data = fs.readFileSync(full);  // throws on read failure
  const ext = path.extname(full).toLowerCase();
  const options = {
    uri: path.basename(full),
    maxIssues: 0,            // unlimited, so the per-code counts are complete
    writeTimestamp: false,
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      const p = path.resolve(path.dirname(full), decodeURIComponent(uri));
      fs.readFile(p, (err, buf) => {
        if (err) reject(err.toString());
        else resolve(new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength));
      });
    }),
  };
  if (ext === '.glb') options.format = 'glb';
  else if (ext === '.gltf') options.format = 'gltf';
  const report = await validator.validateBytes(
      new Uint8Array(data.buffer, data.byteOffset, data.byteLength), options);
  const messages = (report.issues && report.issues.messages) || [];
  return {
    file: file,
    errors: report.issues.numErrors,
    warnings: report.issues.numWarnings,
    error_codes: countCodes(messages, 0),
    warning_codes: countCodes(messages, 1),
  };
}

async function main(argv) {
  if (argv.length === 0 || argv.includes('-h') || argv.includes('--help')) {
    process.stderr.write('usage: node validate_gltf.js FILE [FILE...]\n');
    return argv.length === 0 ? 1 : 0;
  }
  let status = 0;
  for (const file of argv) {
    try {
      process.stdout.write(JSON.stringify(await validateFile(file)) + '\n');
    } catch (e) {
      const msg = (e && e.message) ? e.message : String(e);
      process.stdout.write(JSON.stringify({ file: file, failure: msg }) + '\n');
      process.stderr.write('validate_gltf.js: ' + file + ': ' + msg + '\n');
      status = 2;
    }
  }
  return status;
}

main(process.argv.slice(2)).then(
    (code) => { process.exitCode = code; },
    (e) => { process.stderr.write(String(e) + '\n'); process.exitCode = 2; });
