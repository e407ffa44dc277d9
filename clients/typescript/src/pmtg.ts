// A small TypeScript client of the pmtg gRPC server (pmtg.v1): the calls an
// evaluation needs, with hand-written types for their messages. The .proto
// files are loaded at run time from proto/pmtg/v1 (no code generation), with
// field names kept as in the .proto (snake_case), uint64 as decimal strings
// and bytes as Buffers.
import * as path from "path";
import * as grpc from "@grpc/grpc-js";
import * as protoLoader from "@grpc/proto-loader";

/** The protocol version this client speaks ("MAJOR.MINOR"). */
export const PROTOCOL_VERSION = "1.3";

/** Where the .proto files are: $PMTG_PROTO_DIR, else the repository's proto/. */
export const PROTO_DIR = process.env.PMTG_PROTO_DIR ?? path.resolve(__dirname, "..", "..", "..", "proto");

/** pmtg.v1.TensorSpec */
export interface TensorSpec {
  name: string;
  shape: number[];
  dtype: string;
  low: number[];
  high: number[];
  element_names: string[];
}

/** pmtg.v1.EnvSpec */
export interface EnvSpec {
  observation: TensorSpec;
  action: TensorSpec;
  info_keys: string[];
  max_episode_steps: number;
  control_dt: number;
}

/** pmtg.v1.SuiteInfo */
export interface SuiteInfo {
  id: string;
  name: string;
  version: number;
  description: string;
  env_id: string;
  episodes: number;
  metrics: string[];
  speed_error_bar?: number;
}

/** pmtg.v1.StartEvaluationResponse */
export interface StartEvaluationResponse {
  evaluation_id: string;
  suite: SuiteInfo;
  spec: EnvSpec;
  observation: Buffer;
  protocol_version: string;
}

/** pmtg.v1.EpisodeMetrics */
export interface EpisodeMetrics {
  index: number;
  seed: string;
  episode_return: number;
  steps: number;
  fell: boolean;
  mean_speed_error?: number;
  distance?: number;
  mean_target_distance?: number;
  success?: boolean;
}

/** pmtg.v1.EvaluationStepResponse */
export interface EvaluationStepResponse {
  observation: Buffer;
  reward: number;
  episode_index: number;
  ended: EpisodeMetrics | null;
  finished: boolean;
  report_json: string;
}

/** pmtg.v1.GetServerInfoResponse (the fields used here). */
export interface ServerInfo {
  protocol_version: string;
  server_version: string;
}

/** A refused call: the gRPC status code and the server's message. */
export class PmtgError extends Error {
  constructor(public readonly code: grpc.status, message: string) {
    super(`${grpc.status[code] ?? code}: ${message}`);
  }
}

type Unary = (req: object, meta: grpc.Metadata, opts: grpc.CallOptions, cb: (e: grpc.ServiceError | null, r: any) => void) => void;

/** Little-endian float32 bytes as numbers. */
export function decodeF32(b: Buffer): Float32Array {
  const out = new Float32Array(b.length / 4);
  for (let i = 0; i < out.length; i++) out[i] = b.readFloatLE(4 * i);
  return out;
}

/** Numbers as little-endian float32 bytes. */
export function encodeF32(v: ArrayLike<number>): Buffer {
  const b = Buffer.alloc(4 * v.length);
  for (let i = 0; i < v.length; i++) b.writeFloatLE(v[i], 4 * i);
  return b;
}

/** A connection to one pmtg server. */
export class PmtgClient {
  private readonly stub: grpc.Client & Record<string, Unary>;
  private readonly meta = new grpc.Metadata();

  constructor(public readonly target: string, private readonly timeoutSeconds = 30, token?: string) {
    const def = protoLoader.loadSync(path.join(PROTO_DIR, "pmtg", "v1", "env.proto"), {
      includeDirs: [PROTO_DIR],
      keepCase: true,
      longs: String,
      enums: String,
      defaults: true,
      oneofs: true,
    });
    const pkg = grpc.loadPackageDefinition(def) as any;
    this.stub = new pkg.pmtg.v1.EnvService(target, grpc.credentials.createInsecure());
    if (token) this.meta.set("authorization", `Bearer ${token}`);
  }

  private call<T>(method: string, req: object): Promise<T> {
    const deadline = new Date(Date.now() + this.timeoutSeconds * 1000);
    return new Promise((resolve, reject) =>
      this.stub[method](req, this.meta, { deadline }, (e, r) =>
        e ? reject(new PmtgError(e.code, e.details)) : resolve(r as T)),
    );
  }

  /** GetServerInfo; refuses a server of another protocol major. */
  async serverInfo(): Promise<ServerInfo> {
    const info = await this.call<ServerInfo>("GetServerInfo", {});
    if (info.protocol_version.split(".")[0] !== PROTOCOL_VERSION.split(".")[0]) {
      throw new Error(`server at ${this.target} speaks protocol ${info.protocol_version}, this client ${PROTOCOL_VERSION}`);
    }
    return info;
  }

  /** ListSuites. */
  async listSuites(): Promise<SuiteInfo[]> {
    return (await this.call<{ suites: SuiteInfo[] }>("ListSuites", {})).suites;
  }

  /** StartEvaluation. */
  startEvaluation(suite: string, client: string): Promise<StartEvaluationResponse> {
    return this.call("StartEvaluation", { suite, client, client_protocol_version: PROTOCOL_VERSION });
  }

  /** EvaluationStep. */
  evaluationStep(evaluationId: string, action: ArrayLike<number>): Promise<EvaluationStepResponse> {
    return this.call("EvaluationStep", { evaluation_id: evaluationId, action: encodeF32(action) });
  }

  /**
   * Runs suite `suite` with `policy(observation, spec, step) -> action` and
   * returns the report's text exactly as the server wrote it.
   */
  async evaluate(
    suite: string,
    client: string,
    policy: (obs: Float32Array, spec: EnvSpec, step: number) => ArrayLike<number>,
    progress?: (m: EpisodeMetrics) => void,
  ): Promise<string> {
    const start = await this.startEvaluation(suite, client);
    let obs = decodeF32(start.observation);
    for (let t = 0; ; t++) {
      const r = await this.evaluationStep(start.evaluation_id, policy(obs, start.spec, t));
      if (r.ended && progress) progress(r.ended);
      if (r.finished) return r.report_json;
      obs = decodeF32(r.observation);
    }
  }

  close(): void {
    this.stub.close();
  }
}

/**
 * The example policies every example client implements identically (so the
 * same suite gives the same results_digest in every language): `zero`, the
 * middle of the action bounds; `fixed`, that plus a quarter of the half-range
 * times observation element `i mod obs_dim`, clipped. Computed in double
 * precision and rounded to float32 once, as the C++ and Python ones are.
 */
export function examplePolicy(name: string): (obs: Float32Array, spec: EnvSpec) => Float32Array {
  if (name !== "zero" && name !== "fixed") throw new Error(`--policy ${name}: not zero or fixed`);
  return (obs, spec) => {
    const { low, high } = spec.action;
    const a = new Float32Array(low.length);
    for (let i = 0; i < low.length; i++) {
      const lo = Math.fround(low[i]), hi = Math.fround(high[i]);
      const mid = (lo + hi) / 2, half = (hi - lo) / 2;
      let v = name === "zero" ? mid : mid + 0.25 * half * obs[i % obs.length];
      v = Math.min(Math.max(v, lo), hi);
      a[i] = Math.fround(v);
    }
    return a;
  };
}
