#!/usr/bin/env node
// Runs one evaluation suite on a pmtg server with an example policy and
// prints the report (the server's exact text) to stdout or --out.
//
//   node dist/evaluate.js --target 127.0.0.1:50051 --suite figure-eight-pmtg-v1 --policy fixed [--out report.json]
import * as fs from "fs";
import { PmtgClient, PmtgError, examplePolicy } from "./pmtg";

function args(argv: string[]): Record<string, string> {
  const out: Record<string, string> = { target: "127.0.0.1:50051", policy: "zero" };
  for (let i = 0; i < argv.length; i++) {
    const m = /^--(target|suite|policy|out|token)$/.exec(argv[i]);
    if (!m || i + 1 >= argv.length) throw new Error(`usage: evaluate --suite ID [--target HOST:PORT] [--policy zero|fixed] [--out FILE]; bad argument ${argv[i]}`);
    out[m[1]] = argv[++i];
  }
  if (!out.suite) throw new Error("--suite is required (e.g. figure-eight-pmtg-v1)");
  return out;
}

async function main(): Promise<number> {
  const a = args(process.argv.slice(2));
  const policy = examplePolicy(a.policy);
  const c = new PmtgClient(a.target, 30, a.token ?? process.env.PMTG_AUTH_TOKEN);
  try {
    const info = await c.serverInfo();
    process.stderr.write(`pmtg-server ${info.server_version} (protocol ${info.protocol_version}) at ${a.target}\n`);
    const report = await c.evaluate(a.suite, `pmtg-client-ts (Node ${process.version}), policy ${a.policy}`,
      (obs, spec) => policy(obs, spec),
      (m) => process.stderr.write(`episode ${m.index + 1}: return ${m.episode_return.toFixed(2)}${m.fell ? " (fell)" : ""}\n`));
    if (a.out) fs.writeFileSync(a.out, report); else process.stdout.write(report + "\n");
    const r = JSON.parse(report);
    process.stderr.write(`summary ${JSON.stringify(r.summary)}\nresults_digest ${r.results_digest}\n`);
    return 0;
  } finally {
    c.close();
  }
}

main().then((code) => process.exit(code), (e: unknown) => {
  process.stderr.write(`error: ${e instanceof PmtgError || e instanceof Error ? e.message : String(e)}\n`);
  process.exit(1);
});
