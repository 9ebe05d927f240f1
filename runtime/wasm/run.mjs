// Runs a WASI (preview 1) program, such as hemopinn-eval built for wasm32-wasip1, under Node's
// WASI: `node runtime/wasm/run.mjs PROGRAM.wasm ARGS...`. The host's root folder is the
// program's root, so absolute paths (the model file) read as on the host (relative ones do
// not: WASI programs start in /); the environment is the host's (HEMOPINN_RUNTIME_KERNEL);
// stdout, stderr and the exit code are the program's. Used by scripts/edge_check.sh (docs/edge.md).
import { readFile } from "node:fs/promises";
import process from "node:process";
import { WASI } from "node:wasi";

const [program, ...args] = process.argv.slice(2);
if (!program) {
  process.stderr.write("usage: node runtime/wasm/run.mjs PROGRAM.wasm ARGS...\n");
  process.exit(2);
}
const wasi = new WASI({
  version: "preview1",
  args: [program, ...args],
  env: process.env,
  preopens: { "/": "/" },
  returnOnExit: true,
});
const module = await WebAssembly.compile(await readFile(program));
const instance = await WebAssembly.instantiate(module, wasi.getImportObject());
process.exitCode = wasi.start(instance);
