// The C++ example client of pmtg (issue 16): runs one evaluation suite on a
// pmtg server with an example policy and prints the report (the server's
// exact text) to stdout or --out.
//
//   ./build/pmtg-evaluate --target 127.0.0.1:50051 --suite figure-eight-pmtg-v1 --policy fixed [--out FILE]
//
// The example policies are the ones every example client implements the same
// way, so a suite gives the same results_digest in every language: `zero`
// (the middle of the action bounds) and `fixed` (that plus a quarter of the
// half-range times observation element i mod obs_dim, clipped), computed in
// double precision and rounded to float once.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pmtg/v1/env.grpc.pb.h"

namespace {

constexpr const char* kProtocolVersion = "1.3";

std::vector<float> DecodeF32(const std::string& bytes) {
  // Little-endian on the wire; this client assumes a little-endian host (x86-64, aarch64).
  std::vector<float> out(bytes.size() / 4);
  if (!out.empty()) std::memcpy(out.data(), bytes.data(), out.size() * 4);
  return out;
}

std::string EncodeF32(const std::vector<float>& v) {
  std::string out(v.size() * 4, '\0');
  if (!v.empty()) std::memcpy(out.data(), v.data(), out.size());
  return out;
}

std::vector<float> Act(const std::string& policy, const std::vector<float>& obs, const pmtg::v1::TensorSpec& action) {
  std::vector<float> a(action.low_size());
  for (int i = 0; i < action.low_size(); ++i) {
    const double lo = action.low(i), hi = action.high(i);
    const double mid = (lo + hi) / 2, half = (hi - lo) / 2;
    double v = policy == "zero" ? mid : mid + 0.25 * half * static_cast<double>(obs[i % obs.size()]);
    v = std::min(std::max(v, lo), hi);
    a[i] = static_cast<float>(v);
  }
  return a;
}

// A refused call: the status code's name and the server's message.
int Fail(const char* call, const grpc::Status& s) {
  std::cerr << "error: " << call << ": gRPC status " << s.error_code() << ": " << s.error_message() << "\n";
  return 1;
}

std::unique_ptr<grpc::ClientContext> Context(const std::string& token) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
  return ctx;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> a = {{"target", "127.0.0.1:50051"}, {"policy", "zero"}};
  for (int i = 1; i < argc; i += 2) {
    std::string k = argv[i];
    if (k.rfind("--", 0) != 0 || i + 1 >= argc ||
        (k != "--target" && k != "--suite" && k != "--policy" && k != "--out" && k != "--token")) {
      std::cerr << "usage: pmtg-evaluate --suite ID [--target HOST:PORT] [--policy zero|fixed] [--out FILE]; bad argument "
                << k << "\n";
      return 2;
    }
    a[k.substr(2)] = argv[i + 1];
  }
  if (a["suite"].empty()) {
    std::cerr << "error: --suite is required (e.g. figure-eight-pmtg-v1)\n";
    return 2;
  }
  if (a["policy"] != "zero" && a["policy"] != "fixed") {
    std::cerr << "error: --policy " << a["policy"] << ": not zero or fixed\n";
    return 2;
  }
  const char* env_token = std::getenv("PMTG_AUTH_TOKEN");
  const std::string token = a.count("token") ? a["token"] : (env_token ? env_token : "");
  auto stub = pmtg::v1::EnvService::NewStub(grpc::CreateChannel(a["target"], grpc::InsecureChannelCredentials()));

  pmtg::v1::GetServerInfoResponse info;
  grpc::Status s = stub->GetServerInfo(Context(token).get(), pmtg::v1::GetServerInfoRequest(), &info);
  if (!s.ok()) return Fail("GetServerInfo", s);
  if (info.protocol_version().substr(0, info.protocol_version().find('.')) != "1") {
    std::cerr << "error: server speaks protocol " << info.protocol_version() << ", this client " << kProtocolVersion << "\n";
    return 1;
  }
  std::cerr << "pmtg-server " << info.server_version() << " (protocol " << info.protocol_version() << ") at "
            << a["target"] << "\n";

  pmtg::v1::StartEvaluationRequest start_req;
  start_req.set_suite(a["suite"]);
  start_req.set_client(std::string("pmtg-evaluate (C++, gRPC ") + grpc::Version() + "), policy " + a["policy"]);
  start_req.set_client_protocol_version(kProtocolVersion);
  pmtg::v1::StartEvaluationResponse started;
  s = stub->StartEvaluation(Context(token).get(), start_req, &started);
  if (!s.ok()) return Fail("StartEvaluation", s);

  std::vector<float> obs = DecodeF32(started.observation());
  pmtg::v1::EvaluationStepRequest step_req;
  step_req.set_evaluation_id(started.evaluation_id());
  std::string report;
  for (;;) {
    step_req.set_action(EncodeF32(Act(a["policy"], obs, started.spec().action())));
    pmtg::v1::EvaluationStepResponse r;
    s = stub->EvaluationStep(Context(token).get(), step_req, &r);
    if (!s.ok()) return Fail("EvaluationStep", s);
    if (r.has_ended()) {
      std::cerr << "episode " << r.ended().index() + 1 << ": return " << r.ended().episode_return()
                << (r.ended().fell() ? " (fell)" : "") << "\n";
    }
    if (r.finished()) {
      report = r.report_json();
      break;
    }
    obs = DecodeF32(r.observation());
  }
  if (a.count("out")) {
    std::ofstream(a["out"], std::ios::binary) << report;
  } else {
    std::cout << report << "\n";
  }
  const std::string key = "\"results_digest\":\"";
  const auto at = report.find(key);
  if (at != std::string::npos) {
    std::cerr << "results_digest " << report.substr(at + key.size(), report.find('"', at + key.size()) - at - key.size())
              << "\n";
  }
  return 0;
}
