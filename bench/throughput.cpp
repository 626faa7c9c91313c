// Throughput of the retargeting paths against ceilings measured in the same run (issue 6).
//
//   throughput [DATA_DIR] [--json] [--min-time SECONDS] [--threads N] [--device NAME] [--quick]
//
// --quick: rigify_human only, imitation and FABRIK (CPU and GPU), no planting or batch figures:
// the figures a kernel change is judged by, in a few seconds.
// --device: only Vulkan devices whose name contains NAME ("llvmpipe"); by default the best one
// (a discrete GPU before an integrated one before a CPU implementation).
// DATA_DIR defaults to the repository's tests/data. Workloads, on the bundled data:
//   1-3. cmu_01_01.bvh (2752 frames) onto rigify_human.glb (67 joints) and onto CesiumMan.gltf (19
//        joints): imitation only (IK off), FABRIK / CCD / Jacobian DLS on the four limbs (arms and
//        legs; other chains off), each through retarget_clip with 1 thread and with all threads.
//   1-3 on the GPU backend too (one job of the whole clip, and 100 jobs that split it, in one run());
//        a plan that runs on the CPU there says so on its line.
//   3b.  planting's cost, cmu_01_01.bvh onto rigify_human.glb and CesiumMan.gltf with the default
//        settings (IK auto: the legs, contact anchors): imitation only (IK off), the defaults without
//        contacts, with the clip's contacts (planting: landing points, then FABRIK on the planted
//        frames), and the full pipeline (detect_contacts on the clip, then the planted retarget);
//        CPU 1 thread and all threads, the GPU backend (one job) without and with contacts; each
//        as a ratio to imitation only on the same device.
//   4.   batch scaling: 1, 10, 100, 1000 jobs of cesiumman_walk.bvh (48 frames) onto CesiumMan,
//        each job compile_plan + sample_dense + retarget_clip, jobs spread over all threads the way
//        `chainshift bake` spreads them (one thread per job when several run at once); on the GPU,
//        the workers compile and sample, then every job goes in one run().
//   5.   end-to-end `chainshift bake` with files in and out: bench/bake.sh (peak memory by /usr/bin/time).
// Beside each figure: its ratio to a memory-bandwidth ceiling measured in the same run (a
// STREAM-style copy that moves as many bytes as the workload reads and writes: the source's and the
// target's local TRS of every frame) and the all-threads / 1-thread scaling.
// Timing: one warm-up call, then calls until --min-time seconds have passed (at least 3); the
// median call counts, so one preempted call on a noisy machine does not move a figure.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "chainshift/retarget.h"

// cmake/bench.cmake defines CHAINSHIFT_BENCH_GPU when the Vulkan backend (chainshift_gpu) is built.
#if defined(CHAINSHIFT_BENCH_GPU) && __has_include("chainshift/gpu.h")
#include "chainshift/gpu.h"
#define CHAINSHIFT_HAVE_GPU 1
#else
#define CHAINSHIFT_HAVE_GPU 0
#endif

#ifndef CHAINSHIFT_BENCH_DATA_DIR
#define CHAINSHIFT_BENCH_DATA_DIR "tests/data"
#endif

using namespace chainshift;
using Clock = std::chrono::steady_clock;

namespace {

struct Options {
  std::string data_dir = CHAINSHIFT_BENCH_DATA_DIR;
  bool json = false;
  double min_time = 1.0;  // seconds per measured figure
  int threads = 0;        // 0 = all cores
  std::string device;     // only Vulkan devices whose name contains this (default: the best one)
  bool quick = false;     // rigify_human only, imitation and FABRIK, no planting or batch figures
};

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Seconds of CPU time this process has used, every thread (lavapipe's workers included).
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The median process CPU seconds per call of the last time_median(): other processes on a shared
// machine move it far less than wall time, so it compares kernels when wall times scatter.
double g_last_cpu_seconds = 0.0;

// Median seconds per call of `fn`, after one warm-up call.
double time_median(const std::function<void()>& fn, double min_time) {
  fn();
  std::vector<double> samples, cpu;
  const auto start = Clock::now();
  while (samples.size() < 3 || seconds_since(start) < min_time) {
    const double c0 = process_cpu_seconds();
    const auto t0 = Clock::now();
    fn();
    samples.push_back(seconds_since(t0));
    cpu.push_back(process_cpu_seconds() - c0);
  }
  std::nth_element(cpu.begin(), cpu.begin() + cpu.size() / 2, cpu.end());
  g_last_cpu_seconds = cpu[cpu.size() / 2];
  std::nth_element(samples.begin(), samples.begin() + samples.size() / 2, samples.end());
  return samples[samples.size() / 2];
}

// Runs fn(w) on `threads` threads (the calling one included) and joins them.
void parallel(int threads, const std::function<void(int)>& fn) {
  if (threads <= 1) return fn(0);
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(fn, w);
  fn(0);
  for (auto& t : pool) t.join();
}

// STREAM-style copy ceiling: moves `bytes` in total (half read, half written), split into
// contiguous ranges over `threads`. The buffers are as large as the workload's, so they sit in the
// same level of the memory hierarchy. Returns seconds per copy (median).
struct CopyCeiling {
  std::vector<std::byte> from, to;
  double seconds = 0.0;
  double gb_per_s() const { return static_cast<double>(from.size() + to.size()) / seconds / 1e9; }

  CopyCeiling(size_t bytes, int threads, double min_time) : from(bytes / 2), to(bytes / 2) {
    std::memset(from.data(), 1, from.size());
    std::memset(to.data(), 0, to.size());
    const size_t n = from.size();
    seconds = time_median(
        [&] {
          parallel(threads, [&](int w) {
            const size_t a = n * w / threads, b = n * (w + 1) / threads;
            std::memcpy(to.data() + a, from.data() + a, b - a);
          });
        },
        min_time);
  }
};

struct Loaded {
  Character character;
  Rig rig;
};

std::unique_ptr<Loaded> load(const std::string& path) {
  auto l = std::make_unique<Loaded>();
  l->character = io::load_character(path).take();
  l->rig = make_rig(l->character).take();
  return l;
}

// Target chains paired with CMU's four limb chains (shoulders -> hands, hip joints -> feet).
std::vector<std::string> limb_chains(const Rig& source, const Rig& target, const ChainMapping& m) {
  static const char* kLimbs[] = {"LeftShoulder", "RightShoulder", "LHipJoint", "RHipJoint"};
  std::vector<std::string> out;
  for (const ChainPair& p : m.pairs) {
    if (p.source_chain < 0) continue;
    const std::string& s = source.armature.chains[p.source_chain].name;
    for (const char* limb : kLimbs)
      if (s == limb) out.push_back(target.armature.chains[p.target_chain].name);
  }
  return out;
}

struct Workload {
  std::string name;
  bool ik = false;
  Solver solver = Solver::kFabrik;
};

std::string fmt_rate(double v) {
  char buf[64];
  if (v >= 1e9) std::snprintf(buf, sizeof buf, "%.2f G", v / 1e9);
  else if (v >= 1e6) std::snprintf(buf, sizeof buf, "%.2f M", v / 1e6);
  else if (v >= 1e3) std::snprintf(buf, sizeof buf, "%.1f k", v / 1e3);
  else std::snprintf(buf, sizeof buf, "%.1f ", v);
  return buf;
}

#if CHAINSHIFT_HAVE_GPU
// The Vulkan backend, when a device exists (lavapipe here). Null, with the reason, otherwise.
struct GpuBench {
  std::optional<gpu::Context> context;
  std::unique_ptr<gpu::VulkanRetargeter> retargeter;
  std::string device, error;
  explicit GpuBench(const std::string& name) {
    gpu::ContextOptions co;
    co.device_name_contains = name;
    auto c = gpu::Context::create(co);
    if (!c) {
      error = c.error().what();
      return;
    }
    context.emplace(std::move(c).take());
    gpu::RetargeterOptions o;
    o.log = [](const std::string&) {};
    retargeter = std::make_unique<gpu::VulkanRetargeter>(gpu::VulkanRetargeter::create(*context, o).take());
    device = context->device_name();
  }
};

// `jobs` jobs of one plan that together cover every frame of `dense` once (job k: frames
// [k n / jobs, (k + 1) n / jobs)), in one run(). Median seconds per run() and the last run's stats.
struct GpuTiming {
  double seconds = 0.0, cpu_seconds = 0.0, device_ms = 0.0, upload_ms = 0.0, download_ms = 0.0;
  int submissions = 0;
};
GpuTiming time_gpu(GpuBench& g, const RetargetPlan& plan, const DenseClip& dense, int jobs,
                   double min_time) {
  g.retargeter->clear_plans().take();
  const int p = g.retargeter->add_plan(plan).take();
  std::vector<gpu::Job> list;
  for (int k = 0; k < jobs; ++k) {
    const int a = static_cast<int>(static_cast<long long>(dense.frames) * k / jobs);
    const int b = static_cast<int>(static_cast<long long>(dense.frames) * (k + 1) / jobs);
    list.push_back({p, &dense, a, b - a});
  }
  GpuTiming t;
  t.seconds = time_median([&] { (void)g.retargeter->run(list).take(); }, min_time);
  t.cpu_seconds = g_last_cpu_seconds;
  const gpu::RunStats& st = g.retargeter->last_run();
  t.device_ms = st.gpu_ms;
  t.upload_ms = st.upload_ms;
  t.download_ms = st.download_ms;
  t.submissions = st.submissions;
  return t;
}
#endif

// Planting's cost (workload 3b); prints its lines and returns its JSON.
// `ceiling1`, `ceiling_all`: the same-bytes copy's character-frames/s, 1 thread and all threads.
nlohmann::json planting_cost(const Options& o, int all, const Loaded& source, const Clip& clip, const DenseClip& dense,
                             const Loaded& target, const char* target_file, double ceiling1, double ceiling_all
#if CHAINSHIFT_HAVE_GPU
                             ,
                             GpuBench& g
#endif
) {
  const ChainMapping mapping = match_chains(source.rig, target.rig);
  RetargetSettings imitation;
  imitation.defaults.ik = IkMode::kOff;
  const RetargetSettings defaults;
  const RetargetPlan imitation_plan = compile_plan(source.rig, target.rig, mapping, imitation, &clip).take();
  const RetargetPlan plan = compile_plan(source.rig, target.rig, mapping, defaults, &clip).take();
  auto contacts_of = [&] {
    return detect_contacts(source.character.skeleton, dense, plan.source_contact_joints, source.rig.frame.up, source.rig.frame.height,
                           defaults.contacts);
  };
  const std::vector<FootContact> contacts = contacts_of();
  if (!plants(plan, contacts)) throw Error(std::string("planting: nothing planted onto ") + target_file);
  int planted_frames = 0;
  {
    const std::vector<glm::vec4> table = plant_targets(plan, dense, contacts);
    const size_t nc = plan.ik_chains.size();
    for (int f = 0; f < dense.frames; ++f)
      for (size_t c = 0; c < nc; ++c)
        if (table[static_cast<size_t>(f) * plant_row(plan) + c].w > 0.0f) {
          ++planted_frames;
          break;
        }
  }
  if (!o.json)
    std::printf("planting: cmu_01_01.bvh -> %s, default settings, %zu contacts, %d of %d frames with a planted foot\n", target_file,
                contacts.size(), planted_frames, dense.frames);
  struct Row {
    const char* name;
    std::function<void(int)> cpu;
  };
  const std::vector<Row> rows = {
      {"imitation only (IK off)", [&](int threads) { (void)retarget_clip(imitation_plan, dense, threads); }},
      {"defaults, no contacts", [&](int threads) { (void)retarget_clip(plan, dense, threads); }},
      {"defaults, planted", [&](int threads) { (void)retarget_clip(plan, dense, threads, &contacts); }},
      {"full: contacts + planted", [&](int threads) {
         const std::vector<FootContact> found = contacts_of();
         (void)retarget_clip(plan, dense, threads, &found);
       }},
  };
  nlohmann::json j;
  j["target"] = target_file;
  j["contacts"] = contacts.size();
  j["planted_frames"] = planted_frames;
  const int counts[2] = {1, all};
  const double ceilings[2] = {ceiling1, ceiling_all};
  double base[2] = {0.0, 0.0};
  std::map<std::string, double> cpu1;  // per row: the 1-thread CPU figure
  for (const Row& r : rows) {
    nlohmann::json row;
    for (int k = 0; k < 2; ++k) {
      const double rate = dense.frames / time_median([&] { r.cpu(counts[k]); }, o.min_time);
      if (base[k] == 0.0) base[k] = rate;
      if (k == 0) cpu1[r.name] = rate;
      if (!o.json)
        std::printf("  CPU %d thread%s %-26s %9scf/s  %.2f of imitation only, %5.1f%% of copy, %.2fx 1-thread CPU\n", counts[k],
                    counts[k] == 1 ? " " : "s", r.name, fmt_rate(rate).c_str(), rate / base[k], 100.0 * rate / ceilings[k],
                    rate / cpu1[r.name]);
      row[k == 0 ? "cpu_1" : "cpu_all"] = {
          {"cfps", rate}, {"of_imitation", rate / base[k]}, {"of_copy", rate / ceilings[k]}, {"vs_cpu_1", rate / cpu1[r.name]}};
    }
    j["rows"][r.name] = row;
  }
#if CHAINSHIFT_HAVE_GPU
  if (g.context) {
    g.retargeter->clear_plans().take();
    const int pi = g.retargeter->add_plan(imitation_plan).take();
    const int pd = g.retargeter->add_plan(plan).take();
    if (!g.retargeter->on_gpu(pi) || !g.retargeter->on_gpu(pd)) throw Error("planting: a default plan runs on the CPU");
    struct GpuRow {
      const char* name;
      gpu::Job job;
    };
    const std::vector<GpuRow> gpu_rows = {{"imitation only (IK off)", {pi, &dense, 0, -1}},
                                          {"defaults, no contacts", {pd, &dense, 0, -1}},
                                          {"defaults, planted", {pd, &dense, 0, -1, &contacts}}};
    double gbase = 0.0;
    for (const GpuRow& r : gpu_rows) {
      const double rate = dense.frames / time_median([&] { (void)g.retargeter->run({r.job}).take(); }, o.min_time);
      if (gbase == 0.0) gbase = rate;
      const gpu::RunStats& st = g.retargeter->last_run();
      if (!o.json)
        std::printf("  GPU 1 job   %-26s %9scf/s  %.2f of imitation only, %5.1f%% of copy, %.2fx 1-thread CPU (upload %.1f ms, device %.1f ms)\n",
                    r.name, fmt_rate(rate).c_str(), rate / gbase, 100.0 * rate / ceiling_all, rate / cpu1[r.name], st.upload_ms, st.gpu_ms);
      j["rows"][r.name]["gpu_1_job"] = {{"cfps", rate},          {"of_imitation", rate / gbase},    {"of_copy_all", rate / ceiling_all},
                                        {"vs_cpu_1", rate / cpu1[r.name]}, {"upload_ms", st.upload_ms}, {"device_ms", st.gpu_ms}};
    }
  }
#endif
  if (!o.json) std::printf("\n");
  return j;
}

// Batch scaling: `run(jobs)` timed for 1, 10, 100 and 1000 jobs of `frames` frames each; prints a
// line per row and the cost per extra job (wall clock).
nlohmann::json batch_scaling(const Options& o, const char* label, int frames, const std::function<void(int)>& run) {
  nlohmann::json rows = nlohmann::json::array();
  double first_ms = 0.0, last_ms = 0.0;
  int first_jobs = 0, last_jobs = 0;
  for (int jobs : {1, 10, 100, 1000}) {
    const double ms = time_median([&] { run(jobs); }, o.min_time) * 1e3;
    const double cfps = static_cast<double>(jobs) * frames / (ms * 1e-3);
    const double extra = rows.empty() ? 0.0 : (ms - last_ms) / (jobs - last_jobs);
    if (rows.empty()) first_ms = ms, first_jobs = jobs;
    if (!o.json) {
      std::printf("  %s %5d jobs: %9.2f ms, %9scf/s, %.3f ms per job", label, jobs, ms, fmt_rate(cfps).c_str(), ms / jobs);
      if (!rows.empty()) std::printf(", %.3f ms per extra job", extra);
      std::printf("\n");
    }
    rows.push_back({{"jobs", jobs}, {"ms", ms}, {"cfps", cfps}, {"ms_per_job", ms / jobs}, {"ms_per_extra_job", extra}});
    last_ms = ms;
    last_jobs = jobs;
  }
  const double per_extra = (last_ms - first_ms) / (last_jobs - first_jobs);
  if (!o.json) std::printf("  %s cost per extra job (%d -> %d jobs): %.3f ms\n", label, first_jobs, last_jobs, per_extra);
  return {{"frames_per_job", frames}, {"rows", rows}, {"ms_per_extra_job", per_extra}};
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") o.json = true;
    else if (a == "--min-time" && i + 1 < argc) o.min_time = std::stod(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) o.threads = std::stoi(argv[++i]);
    else if (a == "--device" && i + 1 < argc) o.device = argv[++i];
    else if (a == "--quick") o.quick = true;
    else if (a == "-h" || a == "--help") {
      std::printf("usage: throughput [DATA_DIR] [--json] [--min-time SECONDS] [--threads N] [--device NAME] [--quick]\n");
      return 0;
    } else if (i == 1 && a.rfind("--", 0) != 0) o.data_dir = a;
    else {
      std::fprintf(stderr, "throughput: unknown argument '%s'\n", a.c_str());
      return 2;
    }
  }
  const int all = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  nlohmann::json report;
  report["threads"] = all;
  report["min_time_s"] = o.min_time;

  try {
#if CHAINSHIFT_HAVE_GPU
    GpuBench g(o.device);
    report["gpu_device"] = g.context ? nlohmann::json(g.device) : nlohmann::json(nullptr);
    if (!g.context) report["gpu_error"] = g.error;
#endif
    const auto source = load(o.data_dir + "/cmu_01_01.bvh");
    const Clip& clip = source->character.clips.at(0);
    const DenseClip dense = sample_dense(source->character.skeleton, clip);
    const int sj = dense.joints;
    std::vector<Workload> workloads = {
        {"imitation", false, Solver::kFabrik},
        {"fabrik", true, Solver::kFabrik},
        {"ccd", true, Solver::kCcd},
        {"jacobian", true, Solver::kJacobian},
    };
    if (o.quick) workloads.resize(2);
    std::vector<const char*> targets = {"rigify_human.glb", "cesiumman/CesiumMan.gltf"};
    if (o.quick) targets.resize(1);
    if (!o.json)
      std::printf("chainshift throughput: %d threads, %.2f s per figure; character-frames/s (cf/s), target joints/s (j/s);\n"
                  "'of copy' = fraction of a same-bytes STREAM copy ceiling with the same threads\n\n",
                  all, o.min_time);
    nlohmann::json cpu = nlohmann::json::array();
    std::map<std::string, std::pair<double, double>> ceilings;  // per target: copy ceiling cf/s, 1 thread and all
    for (const char* target_file : targets) {
      const auto target = load(o.data_dir + "/" + target_file);
      const ChainMapping mapping = match_chains(source->rig, target->rig);
      const std::vector<std::string> limbs = limb_chains(source->rig, target->rig, mapping);
      if (limbs.size() != 4) throw Error(std::string(target_file) + ": found " + std::to_string(limbs.size()) + " limb chains, want 4");
      const int tj = target->character.skeleton.joint_count();
      // Bytes one frame reads and writes: source local TRS in, target local TRS out.
      const size_t frame_bytes = (static_cast<size_t>(sj) + tj) * sizeof(Transform);
      const CopyCeiling copy1(frame_bytes * dense.frames, 1, o.min_time);
      const CopyCeiling copy_all(frame_bytes * dense.frames, all, o.min_time);
      const double ceiling1 = dense.frames / copy1.seconds, ceiling_all = dense.frames / copy_all.seconds;
      ceilings[target_file] = {ceiling1, ceiling_all};
      if (!o.json)
        std::printf("%s -> %s (%d -> %d joints, %d frames, %zu B/frame): copy ceiling %s cf/s (%.1f GB/s) 1 thread, %s cf/s (%.1f GB/s) %d threads\n",
                    "cmu_01_01.bvh", target_file, sj, tj, dense.frames, frame_bytes, fmt_rate(ceiling1).c_str(), copy1.gb_per_s(),
                    fmt_rate(ceiling_all).c_str(), copy_all.gb_per_s(), all);
      nlohmann::json t;
      t["source"] = "cmu_01_01.bvh";
      t["target"] = target_file;
      t["source_joints"] = sj;
      t["target_joints"] = tj;
      t["frames"] = dense.frames;
      t["bytes_per_frame"] = frame_bytes;
      t["copy_ceiling_cfps"] = {{"1", ceiling1}, {"all", ceiling_all}};
      t["copy_gbps"] = {{"1", copy1.gb_per_s()}, {"all", copy_all.gb_per_s()}};
      for (const Workload& w : workloads) {
        RetargetSettings settings;
        settings.defaults.ik = IkMode::kOff;
        if (w.ik)
          for (const std::string& limb : limbs) {
            ChainSettings cs = settings.defaults;
            cs.ik = IkMode::kOn;
            cs.solver = w.solver;
            settings.chains[limb] = cs;
          }
        const RetargetPlan plan = compile_plan(source->rig, target->rig, mapping, settings, &clip).take();
        double rate[2];
        double cpu_seconds_1 = 0.0;  // process CPU time per clip, 1 thread
        const int counts[2] = {1, all};
        for (int k = 0; k < 2; ++k) {
          const double s = time_median([&] { (void)retarget_clip(plan, dense, counts[k]); }, o.min_time);
          if (k == 0) cpu_seconds_1 = g_last_cpu_seconds;
          rate[k] = dense.frames / s;
        }
        const double scaling = rate[1] / rate[0];
        if (!o.json) {
          std::printf("  %-10s 1 thread : %9scf/s %9sj/s  %5.1f%% of copy; CPU time %.1f ms per clip\n", w.name.c_str(),
                      fmt_rate(rate[0]).c_str(), fmt_rate(rate[0] * tj).c_str(), 100.0 * rate[0] / ceiling1, cpu_seconds_1 * 1e3);
          std::printf("  %-10s %d threads: %9scf/s %9sj/s  %5.1f%% of copy, scaling %.2fx (%.0f%% of %d)\n", "", all,
                      fmt_rate(rate[1]).c_str(), fmt_rate(rate[1] * tj).c_str(), 100.0 * rate[1] / ceiling_all, scaling,
                      100.0 * scaling / all, all);
        }
        t["workloads"][w.name] = {{"cfps_1", rate[0]},
                                  {"cfps_all", rate[1]},
                                  {"joints_per_s_1", rate[0] * tj},
                                  {"joints_per_s_all", rate[1] * tj},
                                  {"of_copy_1", rate[0] / ceiling1},
                                  {"cpu_ms_1", cpu_seconds_1 * 1e3},
                                  {"of_copy_all", rate[1] / ceiling_all},
                                  {"scaling", scaling}};
#if CHAINSHIFT_HAVE_GPU
        if (g.context) {
          g.retargeter->clear_plans().take();
          const bool on_gpu = g.retargeter->on_gpu(g.retargeter->add_plan(plan).take());
          if (!on_gpu) {
            if (!o.json) std::printf("  %-10s GPU      : runs on the CPU (%s)\n", "", g.retargeter->fallback_reason(0).c_str());
            t["workloads"][w.name]["gpu"] = {{"fallback", g.retargeter->fallback_reason(0)}};
          } else {
            nlohmann::json gj;
            for (int jobs : {1, 100}) {
              const GpuTiming gt = time_gpu(g, plan, dense, jobs, o.min_time);
              const double r = dense.frames / gt.seconds;
              const double device_rate = gt.device_ms > 0 ? dense.frames / (gt.device_ms * 1e-3) : 0.0;
              if (!o.json)
                std::printf("  %-10s GPU %3d job%s: %9scf/s %9sj/s  %5.1f%% of copy, %.2fx 1-thread CPU; device %scf/s "
                            "(upload %.1f ms, device %.1f ms, download %.1f ms); CPU time %.1f ms per clip (%.2fx the 1-thread CPU's)\n",
                            "", jobs, jobs == 1 ? " " : "s", fmt_rate(r).c_str(), fmt_rate(r * tj).c_str(), 100.0 * r / ceiling_all,
                            r / rate[0], fmt_rate(device_rate).c_str(), gt.upload_ms, gt.device_ms, gt.download_ms, gt.cpu_seconds * 1e3,
                            gt.cpu_seconds / cpu_seconds_1);
              gj[std::to_string(jobs) + "_jobs"] = {{"cfps", r},
                                                   {"joints_per_s", r * tj},
                                                   {"of_copy_all", r / ceiling_all},
                                                   {"vs_cpu_1", r / rate[0]},
                                                   {"device_cfps", device_rate},
                                                   {"upload_ms", gt.upload_ms},
                                                   {"device_ms", gt.device_ms},
                                                   {"download_ms", gt.download_ms},
                                                   {"cpu_ms", gt.cpu_seconds * 1e3},
                                                   {"cpu_time_vs_cpu_1", gt.cpu_seconds / cpu_seconds_1},
                                                   {"submissions", gt.submissions}};
            }
            t["workloads"][w.name]["gpu"] = gj;
          }
        }
#endif
      }
      cpu.push_back(t);
      if (!o.json) std::printf("\n");
    }
    report["cpu"] = cpu;
    if (o.quick) {
      if (o.json) std::printf("%s\n", report.dump(2).c_str());
      return 0;
    }

    nlohmann::json planting = nlohmann::json::array();
    for (const char* target_file : {"rigify_human.glb", "cesiumman/CesiumMan.gltf"}) {
      const auto target = load(o.data_dir + "/" + target_file);
      planting.push_back(planting_cost(o, all, *source, clip, dense, *target, target_file, ceilings[target_file].first,
                                       ceilings[target_file].second
#if CHAINSHIFT_HAVE_GPU
                                       ,
                                       g
#endif
                                       ));
    }
    report["planting"] = planting;

    // ---- Batch scaling: the library path `bake` takes per job (compile_plan + sample_dense +
    // retarget), 1 to 1000 jobs of a 48-frame clip. ----
    {
      const auto bsource = load(o.data_dir + "/cesiumman_walk.bvh");
      const auto btarget = load(o.data_dir + "/cesiumman/CesiumMan.gltf");
      const Clip& bclip = bsource->character.clips.at(0);
      const ChainMapping bmap = match_chains(bsource->rig, btarget->rig);
      const RetargetSettings settings;
      const int frames = sample_dense(bsource->character.skeleton, bclip).frames;
      // Compiles and samples jobs [0, jobs) on the workers.
      std::vector<RetargetPlan> plans;
      std::vector<DenseClip> clips;
      auto prepare = [&](int jobs, bool and_retarget_on_cpu) {
        plans.resize(jobs);
        clips.resize(jobs);
        const int workers = std::max(1, std::min(all, jobs));
        const int clip_threads = workers > 1 ? 1 : 0;  // as bake: parallel jobs get one thread each
        std::atomic<int> next{0};
        parallel(workers, [&](int) {
          for (int k = next++; k < jobs; k = next++) {
            plans[k] = compile_plan(bsource->rig, btarget->rig, bmap, settings, &bclip).take();
            clips[k] = sample_dense(bsource->character.skeleton, bclip);
            if (and_retarget_on_cpu) (void)retarget_clip(plans[k], clips[k], clip_threads);
          }
        });
      };
      if (!o.json)
        std::printf("batch: jobs of cesiumman_walk.bvh (%d frames) -> CesiumMan.gltf, each compile_plan + sample_dense + retarget, %d threads\n",
                    frames, all);
      report["batch"] = batch_scaling(o, "cpu", frames, [&](int jobs) { prepare(jobs, true); });
#if CHAINSHIFT_HAVE_GPU
      if (g.context) {
        // The workers compile and sample, then every job goes to the device in one run().
        report["gpu_batch"] = batch_scaling(o, "gpu", frames, [&](int jobs) {
          prepare(jobs, false);
          g.retargeter->clear_plans().take();
          std::vector<gpu::Job> list(jobs);
          for (int k = 0; k < jobs; ++k) list[k] = {g.retargeter->add_plan(plans[k]).take(), &clips[k], 0, -1};
          (void)g.retargeter->run(list).take();
        });
      } else if (!o.json) {
        std::printf("gpu: no Vulkan device (%s)\n", g.error.c_str());
      }
#else
      if (!o.json) std::printf("gpu: not built (no Vulkan SDK at configure time)\n");
#endif
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "throughput: %s\n", e.what());
    return 1;
  }
  if (o.json) std::printf("%s\n", report.dump(2).c_str());
  return 0;
}
