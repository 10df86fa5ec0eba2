// Runs the Khronos glTF validator on one file: prints the report's issue list and summary,
// exits 0 only when the report has zero errors (1 on errors, 2 when the file cannot be read
// or the validator cannot run). Usage: node tests/validate_gltf.mjs FILE.glb|FILE.gltf
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { basename, dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const require = createRequire(import.meta.url);

const file = process.argv[2];
if (!file) {
  console.error('usage: node validate_gltf.mjs FILE');
  process.exit(2);
}

let validator;
try {
  validator = require(resolve(here, 'node_modules', 'gltf-validator'));
} catch (e) {
  console.error(`gltf-validator is not installed (npm ci --prefix ${here}): ${e.message}`);
  process.exit(2);
}

let bytes;
try {
  bytes = new Uint8Array(readFileSync(file));
} catch (e) {
  console.error(`cannot read ${file}: ${e.message}`);
  process.exit(2);
}

try {
  const report = await validator.validateBytes(bytes, {
    uri: basename(file),
    maxIssues: 0,  // 0 = no limit
    externalResourceFunction: (uri) =>
      Promise.resolve(new Uint8Array(readFileSync(resolve(dirname(file), decodeURIComponent(uri))))),
  });
  for (const m of report.issues.messages) {
    const severity = ['error', 'warning', 'info', 'hint'][m.severity] ?? m.severity;
    console.log(`${severity} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  }
  const i = report.issues;
  console.log(`validator ${report.validatorVersion}: ${i.numErrors} errors, ${i.numWarnings} ` +
              `warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  process.exit(i.numErrors === 0 ? 0 : 1);
} catch (e) {
  console.error(`validator failed on ${file}: ${e}`);
  process.exit(2);
}
