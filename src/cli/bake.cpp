// chainshift bake --source FILE_OR_DIR... --target FILE_OR_DIR... --out DIR [--jobs N] [--shard I/N]
//                 [--json report.json] [--report DIR] [--settings F] [--fps N] [--format glb|gltf|bvh] [--device cpu|gpu|auto]
//                 [rig options]
//
// Batch retargeting: every clip of every source onto every target, one job per (source, target)
// pair, jobs on worker threads. Jobs are numbered from 0 (k = source_index * targets +
// target_index), in --shard, the progress lines and the report alike. A failing job is reported
// and the others go on; the exit code is 0 only when every job of this shard succeeded. No job
// writes over an input of the run (a job that would fails). SIGINT or SIGTERM stops the bake
// between jobs and between clips: finished outputs and the report are kept, the jobs that did not
// run are listed, and the exit code is 128 + the signal's number.
// --report DIR: an HTML page of the finished jobs (report.h), written at the end like the JSON report.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "chainshift/retarget.h"
#include "commands.h"
#include "common.h"
#include "device.h"
#include "report.h"
#include "rig_options.h"

namespace chainshift::cli {

namespace {

namespace fs = std::filesystem;

struct BakeArgs {
  std::vector<std::string> sources, targets;
  std::string out_dir, report, report_dir, settings, format = "glb", shard, device = "auto";
  int jobs = 0;
  float fps = -1.0f;  // < 0: not given
  RigArgs source_rig, target_rig;
};

bool has_character_extension(const fs::path& p) {
  const std::string ext = lower(p.extension().string());
  return ext == ".bvh" || ext == ".glb" || ext == ".gltf" || ext == ".fbx";
}

// Files as given; a folder stands for its .bvh/.glb/.gltf/.fbx files (sorted by name, not recursive).
std::vector<std::string> expand(const std::vector<std::string>& inputs, const std::string& what) {
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      std::vector<std::string> found;
      for (const auto& entry : fs::directory_iterator(input, ec))
        if (!entry.is_directory() && has_character_extension(entry.path())) found.push_back(entry.path().string());
      if (ec) throw Error(input + ": cannot list the folder: " + ec.message());
      if (found.empty()) throw Error(input + ": folder holds no .bvh, .glb, .gltf or .fbx file");
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(input, ec)) {
      files.push_back(input);
    } else {
      throw Error(input + ": no such " + what + " file or folder");
    }
  }
  return files;
}

struct Shard {
  int index = 0, count = 1;
};

Shard parse_shard(const std::string& text) {
  Shard s;
  if (text.empty()) return s;
  const size_t slash = text.find('/');
  auto number = [&](const std::string& part) {
    if (part.empty() || part.size() > 9 || !std::all_of(part.begin(), part.end(), [](unsigned char c) { return std::isdigit(c); }))
      throw UsageError("--shard: '" + text + "' is not I/N (0 <= I < N)");
    return std::stoi(part);
  };
  if (slash == std::string::npos) throw UsageError("--shard: '" + text + "' is not I/N (0 <= I < N)");
  s.index = number(text.substr(0, slash));
  s.count = number(text.substr(slash + 1));
  if (s.count < 1 || s.index >= s.count) throw UsageError("--shard: '" + text + "' is not I/N (0 <= I < N)");
  return s;
}

struct Job {
  int index = 0;  // k over all shards
  std::string source, target;
  std::string output_stem;  // DIR/<source stem>__<target stem>
};

struct JobResult {
  bool ran = false;  // false: not started, or stopped by an interruption before its outputs were written
  bool ok = false;
  std::string error;
  std::vector<std::string> outputs;
  struct ClipInfo {
    std::string name, source_clip, output;  // name: in the output; source_clip: in the source
    int frames = 0;
  };
  std::vector<ClipInfo> clips;
  double ms = 0.0;
  JobReport report;  // --report: the job's mapping, figures and thumbnail (filled once it is written)
};

// ---- Interruption (SIGINT, SIGTERM) ----

// The number of the signal that interrupted the bake, 0 while none has. The handler does only what
// is async-signal-safe (a lock-free atomic store, write(2)); workers read it before each job and
// each clip, never in the middle of a write, so no output is left half-written.
std::atomic<int> g_interrupted{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_interrupt(int signal_number) {
  g_interrupted.store(signal_number);
  static const char kLine[] = "\nchainshift: interrupted: stopping after the clips in progress (a second signal ends at once)\n";
  const ssize_t written = ::write(STDERR_FILENO, kLine, sizeof kLine - 1);
  (void)written;
}

// Installs on_interrupt for SIGINT and SIGTERM while a bake runs (one signal each: SA_RESETHAND
// makes a second one end the process at once), unless the signal was ignored when the command
// started (a background job of a script); restores the previous handlers.
class InterruptHandlers {
 public:
  InterruptHandlers() {
    g_interrupted.store(0);
    struct sigaction action {};
    action.sa_handler = on_interrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART | SA_RESETHAND;  // reads and writes in progress go on
    for (int k = 0; k < 2; ++k) {
      sigaction(kSignals[k], nullptr, &previous_[k]);
      if (previous_[k].sa_handler != SIG_IGN) sigaction(kSignals[k], &action, nullptr);
    }
  }
  ~InterruptHandlers() {
    for (int k = 0; k < 2; ++k) sigaction(kSignals[k], &previous_[k], nullptr);
  }
  InterruptHandlers(const InterruptHandlers&) = delete;
  InterruptHandlers& operator=(const InterruptHandlers&) = delete;

 private:
  static constexpr int kSignals[2] = {SIGINT, SIGTERM};
  struct sigaction previous_[2] {};
};

std::string signal_name(int signal_number) {
  return signal_number == SIGINT ? "SIGINT" : signal_number == SIGTERM ? "SIGTERM" : "signal " + std::to_string(signal_number);
}

// Thrown inside a job that an interruption stopped before its outputs were written.
class Interrupted : public Error {
 public:
  Interrupted() : Error("not run: the bake was interrupted by " + signal_name(g_interrupted.load())) {}
};

void stop_if_interrupted() {
  if (g_interrupted.load() != 0) throw Interrupted();
}

// "3, 5-9, 12": job indices, runs of consecutive ones as ranges.
std::string index_list(const std::vector<int>& indices) {
  std::string out;
  for (size_t i = 0; i < indices.size();) {
    size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    out += (out.empty() ? "" : ", ") + std::to_string(indices[i]) + (j > i ? "-" + std::to_string(indices[j]) : "");
    i = j + 1;
  }
  return out;
}

// Targets are read once and shared by every job that needs them (read-only after loading).
class TargetCache {
 public:
  struct Entry {
    std::shared_ptr<const Character> character;
    std::string error;
  };

  Entry get(const std::string& path) {
    std::unique_lock lock(mutex_);
    auto it = entries_.find(path);
    if (it != entries_.end()) {
      std::shared_future<Entry> f = it->second;
      lock.unlock();
      return f.get();
    }
    std::promise<Entry> promise;
    std::shared_future<Entry> f = promise.get_future().share();
    entries_.emplace(path, f);
    lock.unlock();
    Entry e;
    try {
      e.character = std::make_shared<const Character>(io::load_character(path).take());
    } catch (const std::exception& ex) {
      e.error = ex.what();
    }
    promise.set_value(e);
    return e;
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_future<Entry>> entries_;
};

struct BakeContext {
  const BakeArgs& args;
  RetargetSettings settings;
  RunInputs inputs;  // every file of every job, which no job may write over
  TargetCache targets;
  int clip_threads = 0;
  std::mutex gltf_write;  // .gltf outputs of one target share image file names in DIR
  std::unique_ptr<ReportWriter> report;  // --report
};

// A job read, matched and compiled: every clip's plan and dense source frames, then its results.
struct PreparedJob {
  std::shared_ptr<const Character> source, target;
  std::shared_ptr<Character> source_reference, target_reference;  // what the rigs may point into
  Rig source_rig, target_rig;
  ChainMapping mapping;
  std::vector<ClipWork> clips;
  std::vector<DenseClip> results;  // per clip, once run
};

PreparedJob prepare_job(BakeContext& ctx, const Job& job) {
  const BakeArgs& a = ctx.args;
  PreparedJob p;
  p.source = std::make_shared<const Character>(io::load_character(job.source).take());
  const Character& source = *p.source;
  const TargetCache::Entry entry = ctx.targets.get(job.target);
  if (!entry.character) throw Error(entry.error);
  p.target = entry.character;
  const Character& target = *entry.character;
  if (source.clips.empty()) throw Error(job.source + ": has no clips to retarget");

  p.source_rig = a.source_rig.build(source, p.source_reference);
  p.target_rig = a.target_rig.build(target, p.target_reference);
  const Rig& s = p.source_rig;
  const Rig& t = p.target_rig;
  for (const std::string& name : io::settings_chains_unknown_to(ctx.settings, t))
    throw Error(a.settings + ": settings name unknown target chain '" + name + "' (target " + job.target + ")");
  p.mapping = match_chains(s, t);
  for (const Clip& clip : source.clips)
    p.clips.push_back(prepare_clip(s, t, p.mapping, ctx.settings, clip, job.source, job.target).take());
  return p;
}

void write_job(BakeContext& ctx, const Job& job, const PreparedJob& p, JobResult& r) {
  const BakeArgs& a = ctx.args;
  const Character& target = *p.target;
  const bool bvh = a.format == "bvh";
  std::vector<Clip> baked;
  std::set<std::string> used_names;  // bvh: file names; glTF: clip names in the output
  if (!bvh)
    for (const Clip& c : target.clips) used_names.insert(c.name);
  try {
    for (size_t c = 0; c < p.results.size(); ++c) {
      const std::string& clip_name = p.clips[c].name;
      if (bvh) {
        std::string name = file_safe(clip_name);
        for (int k = 2; !used_names.insert(name).second; ++k) name = file_safe(clip_name) + "_" + std::to_string(k);
        const std::string out = job.output_stem + "__" + name + ".bvh";
        ctx.inputs.check_output(out, "job " + std::to_string(job.index) + ": output");
        io::write_bvh(target.skeleton, p.results[c], out).take();
        r.outputs.push_back(out);
        r.clips.push_back({clip_name, clip_name, out, p.clips[c].frames.frames});
      } else {
        const std::string name = unique_clip_name(clip_name, used_names);
        baked.push_back(clip_from_dense(target.skeleton, name, p.results[c]));
        r.clips.push_back({name, clip_name, "", p.clips[c].frames.frames});
      }
    }
    if (!bvh) {
      const std::string out = job.output_stem + "." + a.format;
      for (const std::string& file : gltf_output_files(out, job.target))
        ctx.inputs.check_output(file, "job " + std::to_string(job.index) + ": output");
      std::unique_lock lock(ctx.gltf_write, std::defer_lock);
      if (a.format == "gltf") lock.lock();
      io::write_gltf(target, baked, out).take();
      r.outputs.push_back(out);
      for (auto& c : r.clips) c.output = out;
    }
  } catch (...) {
    // A failed job leaves none of its files behind.
    std::error_code ec;
    for (const std::string& out : r.outputs) fs::remove(out, ec);
    r.outputs.clear();
    throw;
  }
}

// --report: the written job's mapping, warnings and figures per clip, then its thumbnail sheet (of
// its first clip). What fails here is a warning on the page, never a failed job: its outputs are
// written.
void describe_job(const Job& job, const PreparedJob& p, JobResult& r) {
  JobReport& report = r.report;
  report.mapping = mapping_rows(p.source_rig, p.target_rig, p.mapping);
  report.warnings = mapping_warnings(p.source_rig, p.target_rig, p.mapping);
  std::vector<std::string> notes;
  for (const auto& n : p.source->notes) notes.push_back(job.source + ": " + n);
  for (const auto& n : p.target->notes) notes.push_back(job.target + ": " + n);
  for (const ClipWork& clip : p.clips) notes.insert(notes.end(), clip.plan.notes.begin(), clip.plan.notes.end());
  for (const std::string& n : notes)
    if (std::find(report.warnings.begin(), report.warnings.end(), n) == report.warnings.end()) report.warnings.push_back(n);
  for (size_t c = 0; c < p.results.size() && c < r.clips.size(); ++c)
    report.clips.push_back(measure_clip(p.target->skeleton, p.target_rig, p.clips[c], p.results[c], r.clips[c].name));
}

void report_job(BakeContext& ctx, const Job& job, const PreparedJob& p, JobResult& r) noexcept {
  try {
    describe_job(job, p, r);
  } catch (const std::exception& e) {
    r.report.warnings.push_back(std::string("the report's figures failed: ") + e.what());
  }
  if (p.results.empty()) return;
  try {
    ThumbnailInput in;
    in.job = job.index;
    in.source_file = job.source;
    in.target_file = job.target;
    in.source = p.source.get();
    in.target = p.target.get();
    in.source_rig = &p.source_rig;
    in.target_rig = &p.target_rig;
    in.work = &p.clips[0];
    in.result = &p.results[0];
    ctx.report->thumbnail(in, &r.report);
  } catch (const std::exception& e) {
    r.report.warnings.push_back(std::string("no thumbnails: ") + e.what());
  }
}

// Progress: one updating line on a terminal, plain lines otherwise.
class Progress {
 public:
  explicit Progress(int total) : total_(total), tty_(::isatty(STDOUT_FILENO) != 0) {}

  void done(const Job& job, const JobResult& r) {
    std::lock_guard lock(mutex_);
    ++finished_;
    const std::string what = "job " + std::to_string(job.index) + " (" + std::to_string(finished_) + " of " +
                             std::to_string(total_) + " done) " + fs::path(job.source).filename().string() + " -> " +
                             fs::path(job.target).filename().string();
    if (tty_) {
      std::printf("\r\033[K");
      if (!r.ok) {
        std::fflush(stdout);
        std::fprintf(stderr, "chainshift: job %d failed: %s\n", job.index, r.error.c_str());
      }
      std::printf("%s", what.c_str());
    } else if (r.ok) {
      int frames = 0;
      for (const auto& c : r.clips) frames += c.frames;
      std::printf("%s: ok, %zu clip%s, %d frames, %.0f ms -> %s\n", what.c_str(), r.clips.size(),
                  r.clips.size() == 1 ? "" : "s", frames, r.ms, r.outputs.empty() ? "" : r.outputs.front().c_str());
    } else {
      std::printf("%s: FAILED\n", what.c_str());
      std::fflush(stdout);
      std::fprintf(stderr, "chainshift: job %d failed: %s\n", job.index, r.error.c_str());
    }
    std::fflush(stdout);
  }

  void finish() {
    if (tty_ && finished_ > 0) std::printf("\n");
  }

 private:
  std::mutex mutex_;
  int total_ = 0, finished_ = 0;
  bool tty_ = false;
};

void run_bake(const BakeArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  const InterruptHandlers interrupt_handlers;
  const Shard shard = parse_shard(a.shard);
  BakeContext ctx{a, a.settings.empty() ? RetargetSettings{} : io::read_settings(a.settings).take(), {}, {}, 0, {}, {}};
  if (a.fps >= 0.0f) ctx.settings.fps = a.fps;

  const std::vector<std::string> sources = expand(a.sources, "source");
  const std::vector<std::string> targets = expand(a.targets, "target");
  for (const std::string& s : sources) ctx.inputs.add(s, "source");
  for (const std::string& t : targets) ctx.inputs.add(t, "target");
  ctx.inputs.add(a.settings, "--settings");
  a.source_rig.add_inputs(ctx.inputs, "-source");
  a.target_rig.add_inputs(ctx.inputs, "-target");
  {
    std::error_code ec;
    const fs::file_status status = fs::status(a.out_dir, ec);
    if (fs::exists(status) && !fs::is_directory(status))
      throw Error("--out " + a.out_dir + ": is a file, not a folder (give a folder for the outputs)");
    fs::create_directories(a.out_dir, ec);
    if (ec || !fs::is_directory(a.out_dir, ec))
      throw Error("--out " + a.out_dir + ": cannot create the output folder" + (ec ? ": " + ec.message() : ""));
  }
  if (!a.report.empty()) {
    const fs::path report(a.report);
    const fs::path folder = report.has_parent_path() ? report.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) throw Error(a.report + ": report folder '" + folder.string() + "' does not exist");
    ctx.inputs.check_output(a.report, "the report (--json)");
  }
  // Before any job runs: a report that cannot be written (no renderer, no Vulkan device) is an error now.
  if (!a.report_dir.empty()) ctx.report = std::make_unique<ReportWriter>(a.report_dir, ctx.inputs);

  // Job k = source_index * targets + target_index, over all shards, so every shard numbers alike.
  std::vector<Job> all;
  std::map<std::string, int> by_output;
  for (const std::string& src : sources)
    for (const std::string& tgt : targets) {
      Job job;
      job.index = static_cast<int>(all.size());
      job.source = src;
      job.target = tgt;
      job.output_stem = (fs::path(a.out_dir) / (fs::path(src).stem().string() + "__" + fs::path(tgt).stem().string())).string();
      const auto [it, fresh] = by_output.emplace(lower(job.output_stem), job.index);
      if (!fresh)
        throw Error("jobs " + std::to_string(it->second) + " and " + std::to_string(job.index) + " would both write " +
                    job.output_stem + "*: give the sources or targets distinct file names");
      all.push_back(job);
    }
  std::vector<Job> mine;
  for (const Job& job : all)
    if (job.index % shard.count == shard.index) mine.push_back(job);

  int workers = a.jobs > 0 ? a.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::max(1, std::min(workers, static_cast<int>(mine.size())));
  ctx.clip_threads = workers > 1 ? 1 : 0;  // parallel jobs: one thread per job; a single job: all cores
  const std::unique_ptr<Device> device = open_device(a.device);
  std::printf("bake: %zu job%s on %s\n", mine.size(), mine.size() == 1 ? "" : "s", device->description().c_str());
  std::fflush(stdout);
  std::set<std::string> device_notes;

  std::vector<JobResult> results(mine.size());
  Progress progress(static_cast<int>(mine.size()));
  // Runs fn(i) for i in [first, last) on the workers; an exception fails job i only. Once the bake
  // is interrupted, no fn(i) starts (the job did not run) unless `always`.
  auto fail = [&](size_t i, const std::exception& e) {
    JobResult& r = results[i];
    r.ran = dynamic_cast<const Interrupted*>(&e) == nullptr;
    r.ok = false;
    r.error = e.what();
    r.clips.clear();
  };
  auto parallel = [&](size_t first, size_t last, const auto& fn, bool always = false) {
    std::atomic<size_t> next{first};
    auto worker = [&] {
      for (size_t i = next++; i < last; i = next++) {
        try {
          if (!always) stop_if_interrupted();
          fn(i);
        } catch (const std::exception& e) {
          fail(i, e);
        }
      }
    };
    const int n = static_cast<int>(std::min<size_t>(static_cast<size_t>(workers), last - first));
    if (n <= 1) return worker();
    std::vector<std::thread> pool;
    for (int w = 0; w < n; ++w) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  };
  std::vector<std::chrono::steady_clock::time_point> job_start(mine.size());
  auto finish = [&](size_t i) {
    JobResult& r = results[i];
    r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - job_start[i]).count();
    progress.done(mine[i], r);
  };
  if (!device->gpu()) {
    // CPU: each worker reads, retargets and writes one job at a time (memory: one job per worker).
    parallel(0, mine.size(), [&](size_t i) {
      job_start[i] = std::chrono::steady_clock::now();
      try {
        PreparedJob p = prepare_job(ctx, mine[i]);
        std::vector<DeviceWork> work;
        append_work(p.clips, &work);
        for (const DeviceWork& clip : work) {  // a clip at a time, to stop between clips
          stop_if_interrupted();
          p.results.push_back(std::move(device->run({clip}, ctx.clip_threads, nullptr).take().front()));
        }
        write_job(ctx, mine[i], p, results[i]);  // once every clip is done, the job is written whatever comes
        results[i].ran = results[i].ok = true;
        if (ctx.report) report_job(ctx, mine[i], p, results[i]);
      } catch (const std::exception& e) {
        fail(i, e);
      }
      if (results[i].ran) finish(i);
    });
  } else {
    // GPU: groups of jobs; the workers read and compile a group, the device retargets every clip of
    // the group in one batch, the workers write it.
    constexpr size_t kGroup = 64;
    for (size_t first = 0; first < mine.size(); first += kGroup) {
      const size_t last = std::min(mine.size(), first + kGroup);
      std::vector<std::optional<PreparedJob>> prepared(last - first);
      parallel(first, last, [&](size_t i) {
        job_start[i] = std::chrono::steady_clock::now();
        results[i].ran = results[i].ok = true;
        prepared[i - first] = prepare_job(ctx, mine[i]);
      });
      if (g_interrupted.load() != 0) {  // the group is not run: its jobs did not run
        for (size_t i = first; i < last; ++i)
          if (prepared[i - first]) fail(i, Interrupted());
        for (size_t i = first; i < last; ++i)
          if (results[i].ran) finish(i);
        continue;
      }
      std::vector<DeviceWork> work;
      for (auto& p : prepared)
        if (p) append_work(p->clips, &work);
      try {
        std::vector<std::string> notes;
        std::vector<DenseClip> out = device->run(work, 0, &notes).take();
        for (const auto& n : notes) device_notes.insert(n);
        size_t k = 0;
        for (auto& p : prepared)
          if (p)
            for (size_t c = 0; c < p->clips.size(); ++c) p->results.push_back(std::move(out[k++]));
      } catch (const std::exception&) {
        // One job's clip can fail the batch (a clip too long for the device's buffers): each job
        // again on its own, so only the jobs that fail alone fail.
        for (size_t i = first; i < last; ++i) {
          auto& p = prepared[i - first];
          if (!p) continue;
          try {
            std::vector<DeviceWork> own;
            append_work(p->clips, &own);
            std::vector<std::string> notes;
            p->results = device->run(own, 0, &notes).take();
            for (const auto& n : notes) device_notes.insert(n);
          } catch (const std::exception& e) {
            fail(i, e);
            p.reset();
          }
        }
      }
      // Writing is not interrupted: the group's clips are done.
      parallel(
          first, last,
          [&](size_t i) {
            try {
              if (prepared[i - first]) {
                write_job(ctx, mine[i], *prepared[i - first], results[i]);
                if (ctx.report) report_job(ctx, mine[i], *prepared[i - first], results[i]);
              }
            } catch (const std::exception& e) {
              fail(i, e);
            }
            prepared[i - first].reset();
            if (results[i].ran) finish(i);
          },
          /*always=*/true);
    }
  }
  progress.finish();

  int succeeded = 0, failed = 0;
  std::vector<int> not_run;
  for (size_t i = 0; i < mine.size(); ++i) {
    if (!results[i].ran)
      not_run.push_back(mine[i].index);
    else
      (results[i].ok ? succeeded : failed) += 1;
  }
  const int signal_number = not_run.empty() ? 0 : g_interrupted.load();
  const double total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("bake: %d succeeded, %d failed", succeeded, failed);
  if (!not_run.empty()) std::printf(", %zu not run (interrupted by %s)", not_run.size(), signal_name(signal_number).c_str());
  if (shard.count > 1) std::printf(" (shard %d/%d: %zu of %zu jobs)", shard.index, shard.count, mine.size(), all.size());
  std::printf(", %.0f ms\n", total_ms);
  for (const std::string& n : device_notes) std::printf("note: %s\n", n.c_str());
  std::fflush(stdout);

  if (!a.report.empty()) {
    nlohmann::json j;
    j["jobs"] = nlohmann::json::array();
    for (size_t i = 0; i < mine.size(); ++i) {
      const JobResult& r = results[i];
      nlohmann::json job = {{"index", mine[i].index}, {"source", mine[i].source}, {"target", mine[i].target}};
      job["output"] = r.outputs.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.outputs.front());
      if (r.outputs.size() > 1) job["outputs"] = r.outputs;
      job["clips"] = nlohmann::json::array();
      for (const auto& c : r.clips)
        job["clips"].push_back({{"name", c.name}, {"source_clip", c.source_clip}, {"frames", c.frames}, {"output", c.output}});
      job["ok"] = r.ok;
      job["ran"] = r.ran;
      if (!r.ok) job["error"] = r.error;
      job["ms"] = r.ms;
      j["jobs"].push_back(job);
    }
    j["succeeded"] = succeeded;
    j["failed"] = failed;
    j["not_run"] = not_run;
    j["interrupted"] = signal_number != 0 ? nlohmann::json(signal_name(signal_number)) : nlohmann::json(nullptr);
    j["shard"] = {{"index", shard.index}, {"count", shard.count}};
    j["total_jobs"] = all.size();
    j["format"] = a.format;
    j["device"] = device->description();
    j["notes"] = std::vector<std::string>(device_notes.begin(), device_notes.end());
    io::write_file_atomically(a.report, j.dump(2) + "\n").take();
  }
  if (ctx.report) {
    std::vector<JobReport> jobs;
    for (size_t i = 0; i < mine.size(); ++i) {
      JobReport job = std::move(results[i].report);
      job.index = mine[i].index;
      job.source = mine[i].source;
      job.target = mine[i].target;
      job.ok = results[i].ok;
      job.ran = results[i].ran;
      job.error = results[i].error;
      job.ms = results[i].ms;
      job.outputs = results[i].outputs;
      jobs.push_back(std::move(job));
    }
    ReportSummary summary;
    summary.succeeded = succeeded;
    summary.failed = failed;
    summary.not_run = static_cast<int>(not_run.size());
    summary.total_jobs = static_cast<int>(all.size());
    if (signal_number != 0) summary.interrupted = signal_name(signal_number);
    if (shard.count > 1) summary.shard = std::to_string(shard.index) + "/" + std::to_string(shard.count);
    summary.device = device->description();
    summary.format = a.format;
    summary.ms = total_ms;
    const std::string page = ctx.report->write(jobs, summary);
    std::printf("report: %s\n", page.c_str());
    std::fflush(stdout);
  }
  if (signal_number != 0) {
    std::fprintf(stderr, "chainshift: bake interrupted by %s: job%s %s did not run (%zu of %zu); the outputs of the %d finished job%s are kept%s\n",
                 signal_name(signal_number).c_str(), not_run.size() == 1 ? "" : "s", index_list(not_run).c_str(),
                 not_run.size(), mine.size(), succeeded + failed, succeeded + failed == 1 ? "" : "s",
                 a.report.empty() ? "" : (", and " + a.report + " lists every job").c_str());
    throw CLI::RuntimeError(128 + signal_number);
  }
  if (failed > 0) throw CLI::RuntimeError(1);
}

}  // namespace

void register_bake(CLI::App& app) {
  auto a = std::make_shared<BakeArgs>();
  CLI::App* sub = app.add_subcommand(
      "bake",
      "Retarget every clip of every source onto every target, one job per (source, target) pair, in parallel.\n"
      "Outputs: DIR/<source stem>__<target stem>.<format>; for bvh one file per clip, "
      "DIR/<source stem>__<target stem>__<clip>.bvh. A failing job is reported and the others go on; the exit "
      "code is 0 only when every job succeeded.");
  add_input_options(sub);
  sub->add_option("--source", a->sources, "Source files or folders (a folder: its .bvh/.glb/.gltf/.fbx files, sorted, not recursive)")
      ->required();
  sub->add_option("--target", a->targets, "Target files or folders")->required();
  sub->add_option("--out", a->out_dir, "Output folder (created if missing)")->required();
  sub->add_option("--jobs", a->jobs, "Worker threads (default: all cores)")->check(number_at_least(1.0, true));
  sub->add_option("--shard", a->shard,
                  "I/N: run only this shard of the jobs (0 <= I < N). Jobs are numbered k = source_index * "
                  "target_count + target_index, over the expanded lists in the order given; job k belongs to shard "
                  "k % N (k counts from 0, as in the progress lines and the report)");
  sub->add_option("--json", a->report,
                  "Write a JSON report here (atomically): {jobs:[{index, source, target, output, clips:[{name, "
                  "source_clip, frames, output}], ok, ran, error, ms}], succeeded, failed, not_run:[index...], interrupted "
                  "(null, SIGINT or SIGTERM), shard:{index, count}}");
  sub->add_option("--report", a->report_dir,
                  "Write a report a person reads into this folder (created if missing): DIR/index.html, one row per "
                  "job with thumbnails (the preview renderer: needs a Vulkan device), the mapping, quality figures "
                  "(bone-length drift, foot contacts and sliding against the source, distance to the planting goals), "
                  "a foot-height chart and warnings; and the thumbnails as DIR/job<k>_*.png. Written at the end, also "
                  "when interrupted");
  sub->add_option("--settings", a->settings, "Settings JSON (as for retarget)");
  sub->add_option("--fps", a->fps, "Output rate (overrides the settings; 0: the source clip's own frame times)")
      ->check(number_at_least(0.0, false));
  sub->add_option("--format", a->format, "Output format: glb (default), gltf or bvh")->check(one_of({"glb", "gltf", "bvh"}));
  sub->add_option("--device", a->device,
                  "Where frames are evaluated: cpu, gpu (the Vulkan backend, any Vulkan device; none is an error; "
                  "jobs go to the device in batches of 64) or auto (default: a hardware GPU when one exists, else the CPU)")
      ->check(one_of({"cpu", "gpu", "auto"}));
  a->source_rig.add_to(sub, "-source", "source");
  a->target_rig.add_to(sub, "-target", "target");
  sub->callback([a] { run_bake(*a); });
}

}  // namespace chainshift::cli
