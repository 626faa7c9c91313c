// Reader benchmark: the time to read one clip of 2,000 frames as BVH, as glTF (.glb) and as FBX.
//
//   readers [DATA_DIR] [--fbx FILE]... [--keep DIR] [--min-time SECONDS] [--frames N]
//
// The clip is the Fox's Run (DATA_DIR/Fox.glb, 24 joints) looped to N (2,000) frames at 24 fps,
// written once into a temporary folder (--keep DIR: into DIR, kept) as BVH (write_bvh) and as a GLB
// (write_gltf: the Fox with its mesh and clips plus the new one). chainshift writes no FBX, and
// assimp's exporter is no help (5.2.5 cannot read back its own binary export, "block offset is out
// of range", and its ASCII export of this BVH keeps 96 of the 2,000 frames), so the FBX comes from
// Blender: `readers --keep DIR`, then `blender -b -P bench/make_fbx_clip.py -- DIR/clip.bvh
// DIR/clip.fbx`, then `readers --fbx DIR/clip.fbx`. Each reader runs once to warm up, then
// repeatedly for at least --min-time seconds (default 1); the figure is the mean.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "chainshift/io.h"

namespace fs = std::filesystem;
using namespace chainshift;

namespace {

struct Figure {
  double ms = 0.0;
  int frames = 0, joints = 0;
};

Figure time_reader(const std::string& path, double min_time) {
  Character first = io::load_character(path).take();  // warm-up (and the counts)
  Figure f;
  f.joints = first.skeleton.joint_count();
  for (const Clip& c : first.clips) f.frames = std::max<int>(f.frames, static_cast<int>(c.frame_times.size()));
  int runs = 0;
  const auto start = std::chrono::steady_clock::now();
  double elapsed = 0.0;
  do {
    const Character c = io::load_character(path).take();
    if (c.skeleton.joint_count() != f.joints) throw Error(path + ": reads differently on a second run");
    ++runs;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } while (elapsed < min_time);
  f.ms = elapsed * 1000.0 / runs;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data_dir = CHAINSHIFT_BENCH_DATA_DIR;
  std::vector<std::string> extra_fbx;
  std::string keep;
  double min_time = 1.0;
  int frames = 2000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--fbx" && i + 1 < argc) extra_fbx.push_back(argv[++i]);
    else if (a == "--keep" && i + 1 < argc) keep = argv[++i];
    else if (a == "--min-time" && i + 1 < argc) min_time = std::stod(argv[++i]);
    else if (a == "--frames" && i + 1 < argc) frames = std::stoi(argv[++i]);
    else if (a == "--help" || a == "-h") {
      std::printf("usage: readers [DATA_DIR] [--fbx FILE]... [--keep DIR] [--min-time SECONDS] [--frames N]\n");
      return 0;
    } else data_dir = a;
  }
  try {
    const fs::path dir = keep.empty() ? fs::temp_directory_path() / ("chainshift_readers_" + std::to_string(::getpid())) : fs::path(keep);
    fs::create_directories(dir);
    const Character fox = io::read_gltf(data_dir + "/Fox.glb").take();
    const Clip& run = fox.clips.at(static_cast<size_t>(fox.find_clip("Run")));
    std::vector<float> times(static_cast<size_t>(frames)), looped(times.size());
    for (int k = 0; k < frames; ++k) {
      times[k] = static_cast<float>(k) / 24.0f;
      looped[k] = run.start_time() + std::fmod(times[k], run.end_time() - run.start_time());
    }
    DenseClip dense = sample_dense(fox.skeleton, run, looped);
    dense.times = times;
    const std::string bvh = (dir / "clip.bvh").string(), glb = (dir / "clip.glb").string();
    if (io::Status s = io::write_bvh(fox.skeleton, dense, bvh); !s.ok()) throw s.error();
    const Clip baked = clip_from_dense(fox.skeleton, "clip", dense);
    if (io::Status s = io::write_gltf(fox, std::span<const Clip>(&baked, 1), glb); !s.ok()) throw s.error();
    std::printf("chainshift readers: one clip of %d frames (Fox.glb's Run, looped), mean of repeated reads over >= %.2f s\n\n",
                frames, min_time);
    std::printf("%-34s %10s %8s %7s %10s %10s %12s\n", "file", "MB", "frames", "joints", "ms/read", "MB/s", "frames/s");
    std::vector<std::pair<std::string, std::string>> files = {{"BVH (write_bvh)", bvh}, {"GLB (write_gltf, Fox + clip)", glb}};
    for (const std::string& f : extra_fbx) files.emplace_back(fs::path(f).filename().string(), f);
    double bvh_ms = 0.0;
    for (const auto& [label, path] : files) {
      const Figure f = time_reader(path, min_time);
      const double mb = static_cast<double>(fs::file_size(path)) / 1e6;
      if (bvh_ms == 0.0) bvh_ms = f.ms;
      std::printf("%-34s %10.2f %8d %7d %10.2f %10.1f %12.0f  (%.2fx BVH)\n", label.c_str(), mb, f.frames, f.joints, f.ms,
                  mb / (f.ms / 1000.0), f.frames / (f.ms / 1000.0), f.ms / bvh_ms);
    }
    std::error_code ec;
    if (keep.empty()) fs::remove_all(dir, ec);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "readers: %s\n", e.what());
    return 1;
  }
  return 0;
}
