#!/usr/bin/env node
// Validates .glb/.gltf files with the Khronos glTF Validator (npm package gltf-validator, its validateBytes API).
//   node scripts/gltf_validate.js FILE...     (the package is looked up in $MORPHTABLE_GLTF_VALIDATOR_DIR/node_modules,
//                                               else by Node's usual module search)
// Prints one JSON line per file: {"file","errors","warnings","infos","hints","messages":[...]} where messages lists
// every error and warning as "CODE at POINTER: message". Exit status: 0 no errors, 1 errors, 2 usage or I/O,
// 77 the validator is not installed (scripts/install-test-tools.sh installs it).
'use strict';
const fs = require('fs');
const path = require('path');

let validator;
try {
  const dir = process.env.MORPHTABLE_GLTF_VALIDATOR_DIR;
  validator = require(dir ? path.join(dir, 'node_modules', 'gltf-validator') : 'gltf-validator');
} catch (e) {
  console.error('gltf_validate: the npm package gltf-validator is not installed (run scripts/install-test-tools.sh)');
  process.exit(77);
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node scripts/gltf_validate.js FILE...');
  process.exit(2);
}

(async () => {
  let status = 0;
  for (const file of files) {
    let bytes;
    try {
      bytes = new Uint8Array(fs.readFileSync(file));
    } catch (e) {
      console.error(`gltf_validate: ${file}: ${e.message}`);
      process.exit(2);
    }
    const report = await validator.validateBytes(bytes, {
      uri: path.basename(file),
      maxIssues: 0, // all of them
      externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri} not allowed`)),
    });
    const i = report.issues;
    const messages = i.messages
      .filter((m) => m.severity <= 1)
      .map((m) => `${m.severity === 0 ? 'error' : 'warning'} ${m.code} at ${m.pointer || m.offset || '/'}: ${m.message}`);
    console.log(JSON.stringify({
      file, errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, hints: i.numHints, messages,
    }));
    if (i.numErrors > 0) status = 1;
  }
  process.exit(status);
})().catch((e) => {
  console.error(`gltf_validate: ${e && e.message ? e.message : e}`);
  process.exit(2);
});
