// Validate probecut's .gltf files with Khronos' glTF validator (the npm package
// gltf-validator that .ci/clients installs) and print its report per file, as
// JSON: the counts of errors, warnings, infos and hints, and the messages.
//
// usage: node gltf_validate.js FILE.gltf ...
const path = require('path');
const fs = require('fs');
const validator = require(path.join(process.env.PROBECUT_CLIENTS_DIR, 'gltf-validator', 'node_modules', 'gltf-validator'));

async function main() {
  const reports = {};
  for (const file of process.argv.slice(2)) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { uri: file });
    reports[file] = { validator: report.validatorVersion, issues: report.issues, info: report.info };
  }
  console.log('PROBECUT-JSON ' + JSON.stringify(reports));
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
