// Validate a .glb with the Khronos glTF validator (npm package gltf-validator); print its report as JSON.
// usage: node gltf_validate.cjs FILE.glb   (gltf-validator resolvable through NODE_PATH or node_modules)
"use strict";
const fs = require("fs");
const validator = require("gltf-validator");

const data = new Uint8Array(fs.readFileSync(process.argv[2]));
validator
  .validateBytes(data, { maxIssues: 1000 })
  .then((report) => {
    process.stdout.write(JSON.stringify(report) + "\n");
  })
  .catch((err) => {
    process.stderr.write(String(err) + "\n");
    process.exit(2);
  });
