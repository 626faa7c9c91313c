// Hostile input (issue 15): external URIs confined to the model's folder, limits checked before the
// work (each refusal timed: the limit and the time it took are printed and bounded), and outputs
// that cannot escape their folder or be left half-written. Every input is made at test time from
// the bundled files, in a temporary folder.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "../../src/io/io_util.h"
#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::data_path;
using testing::read_all;
using testing::TempDir;
using testing::write_all;

// Time bounds are for a normal build on a loaded 2-core VM (the refusals themselves take 0.05-30 ms
// there; the bounds leave 10-1000x for other jobs on the machine); ASan and UBSan (CI's second
// run) slow the readers down 10x or more.
#if defined(__SANITIZE_ADDRESS__)
constexpr double kTimeSlack = 10.0;
#else
constexpr double kTimeSlack = 1.0;
#endif

// Runs `load`, expects a refusal whose message starts with `file` and holds every word of `words`,
// prints the time it took and checks it against `max_ms` (x kTimeSlack).
void expect_refused(const std::string& label, const std::string& file, const std::function<Result<Character>()>& load,
                    std::initializer_list<std::string> words, double max_ms) {
  SCOPED_TRACE(label);
  const auto start = std::chrono::steady_clock::now();
  const Result<Character> r = load();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(r.ok()) << label << " was accepted";
  const std::string message = r.error().what();
  std::printf("[hostile] %-44s refused in %8.2f ms: %s\n", label.c_str(), ms, message.substr(0, 240).c_str());
  EXPECT_EQ(message.rfind(file, 0), 0u) << "the message does not start with the file: " << message;
  for (const std::string& w : words) EXPECT_NE(message.find(w), std::string::npos) << "'" << w << "' not in: " << message;
  EXPECT_LT(ms, max_ms * kTimeSlack) << label;
}

// Peak resident memory of this process, in MiB.
double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

// CesiumMan (.gltf, .bin and .jpg) copied into `folder`, its JSON edited by `edit`.
std::string cesium_copy(const fs::path& folder, const std::function<void(json&)>& edit = {}) {
  fs::create_directories(folder);
  for (const char* name : {"CesiumMan_data.bin", "CesiumMan_img0.jpg"})
    fs::copy_file(data_path(std::string("cesiumman/") + name), folder / name, fs::copy_options::overwrite_existing);
  json doc = json::parse(read_all(data_path("cesiumman/CesiumMan.gltf")));
  if (edit) edit(doc);
  const fs::path path = folder / "CesiumMan.gltf";
  write_all(path, doc.dump());
  return path.string();
}

// ---- Confinement ----

TEST(HostileConfinement, BufferAndImageUrisOutsideTheModelsFolderAreRefused) {
  TempDir dir;
  const std::string escapes[] = {
      "../../../../etc/passwd", "%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "%2E%2E%2F%2E%2E%2Fetc%2Fpasswd",
      "sub/../../CesiumMan_data.bin", "/etc/passwd", "%2Fetc%2Fpasswd"};
  // Beside the model folder, a file the escapes could reach.
  fs::copy_file(data_path("cesiumman/CesiumMan_data.bin"), dir.path / "CesiumMan_data.bin");
  int k = 0;
  for (const std::string& uri : escapes)
    for (const char* element : {"buffers", "images"}) {
      const fs::path folder = dir.path / ("model" + std::to_string(k++));
      const std::string file = cesium_copy(folder, [&](json& d) { d[element][0]["uri"] = uri; });
      expect_refused(std::string(element) + " uri " + uri, file, [&] { return io::read_gltf(file); },
                     {"uri '" + uri + "'", std::string(element) == "buffers" ? "buffer 0" : "image 0", "outside"}, 500.0);
      EXPECT_FALSE(io::load_character(file).ok());
    }
}

TEST(HostileConfinement, OtherSchemesAndAbsolutePathsAreRefusedEvenWhenOutsideUrisAreAllowed) {
  TempDir dir;
  io::LoadOptions allow;
  allow.allow_outside_uris = true;
  for (const std::string uri : {"file:///etc/passwd", "http://example.com/CesiumMan_data.bin", "ftp:x.bin", "/etc/passwd",
                                "%2Fetc%2Fpasswd"}) {
    const std::string file = cesium_copy(dir.path / "m", [&](json& d) { d["buffers"][0]["uri"] = uri; });
    for (const io::LoadOptions& options : {io::LoadOptions{}, allow})
      expect_refused("scheme or absolute " + uri, file, [&] { return io::read_gltf(file, options); },
                     {"uri '" + uri + "'", uri[0] == '/' || uri[0] == '%' ? "absolute" : "scheme"}, 500.0);
  }
}

TEST(HostileLimits, AnAccessorWithoutBytesCannotClaimMoreThanABuffer) {
  // No bufferView means zeros, which the reader still expands to floats: bounded like a buffer.
  TempDir dir;
  const std::string file = cesium_copy(dir.path / "m", [](json& d) {
    json& output = d["accessors"][d["animations"][0]["samplers"][0]["output"].get<int>()];  // VEC3 or VEC4
    output.erase("bufferView");
    output["count"] = 200'000'000;  // 2.4 GB or more as floats
  });
  expect_refused("accessor of 200 M zeros", file, [&] { return io::read_gltf(file); },
                 {"without a bufferView", "LoadLimits::max_buffer_bytes"}, 500.0);
}

TEST(HostileConfinement, PathsAreComparedByComponentsNotStringPrefixes) {
  // "model" is a string prefix of "model_evil": a prefix check would let ../model_evil/ through.
  TempDir dir;
  cesium_copy(dir.path / "model_evil");
  const std::string file = cesium_copy(dir.path / "model", [](json& d) { d["buffers"][0]["uri"] = "../model_evil/CesiumMan_data.bin"; });
  expect_refused("sibling folder sharing a prefix", file, [&] { return io::read_gltf(file); }, {"model_evil", "outside"}, 500.0);
  // And the folder itself written with `..` inside the model's path still resolves inside.
  const std::string inside = cesium_copy(dir.path / "model2", [](json& d) { d["buffers"][0]["uri"] = "sub/../CesiumMan_data.bin"; });
  fs::create_directories(dir.path / "model2" / "sub");
  const Result<Character> ok = io::read_gltf((dir.path / "model_evil" / ".." / "model2" / "CesiumMan.gltf").string());
  ASSERT_TRUE(ok.ok()) << ok.error().what();
  EXPECT_EQ(ok.value().skeleton.joint_count(), io::read_gltf(data_path("cesiumman/CesiumMan.gltf")).value().skeleton.joint_count());
}

TEST(HostileConfinement, ASymlinkInsideTheFolderPointingOutsideIsRefused) {
  TempDir dir;
  fs::copy_file(data_path("cesiumman/CesiumMan_data.bin"), dir.path / "outside.bin");
  const std::string file = cesium_copy(dir.path / "m", [](json& d) { d["buffers"][0]["uri"] = "link.bin"; });
  fs::create_symlink(dir.path / "outside.bin", dir.path / "m" / "link.bin");
  expect_refused("symlink to a file outside", file, [&] { return io::read_gltf(file); }, {"uri 'link.bin'", "outside"}, 500.0);
  // A symlink that stays inside is fine.
  fs::remove(dir.path / "m" / "link.bin");
  fs::create_symlink(dir.path / "m" / "CesiumMan_data.bin", dir.path / "m" / "link.bin");
  const Result<Character> r = io::read_gltf(file);
  EXPECT_TRUE(r.ok()) << r.error().what();
}

TEST(HostileConfinement, TheOptionAllowsOutsideFilesAndTheWriterStillWritesOnlyIntoItsFolder) {
  TempDir dir;
  fs::create_directories(dir.path / "shared");
  fs::copy_file(data_path("cesiumman/CesiumMan_data.bin"), dir.path / "shared" / "CesiumMan_data.bin");
  fs::copy_file(data_path("cesiumman/CesiumMan_img0.jpg"), dir.path / "shared" / "CesiumMan_img0.jpg");
  const std::string file = cesium_copy(dir.path / "m", [](json& d) {
    d["buffers"][0]["uri"] = "../shared/CesiumMan_data.bin";
    d["images"][0]["uri"] = "%2e%2e/shared/CesiumMan_img0.jpg";
  });
  fs::remove(dir.path / "m" / "CesiumMan_data.bin");
  fs::remove(dir.path / "m" / "CesiumMan_img0.jpg");
  EXPECT_FALSE(io::read_gltf(file).ok());
  io::LoadOptions allow;
  allow.allow_outside_uris = true;
  const Result<Character> r = io::read_gltf(file, allow);
  ASSERT_TRUE(r.ok()) << r.error().what();
  // The process-wide default (what --allow-outside-uris sets) is honoured too, and restored.
  io::default_load_options().allow_outside_uris = true;
  const bool via_default = io::load_character(file).ok();
  io::default_load_options().allow_outside_uris = false;
  EXPECT_TRUE(via_default);
  EXPECT_FALSE(io::load_character(file).ok());

  // Written as .gltf, the image lands in the output folder under its own name, nowhere else.
  fs::create_directories(dir.path / "out");
  const auto listing = [](const fs::path& folder) {
    std::set<std::string> names;
    for (const auto& e : fs::recursive_directory_iterator(folder)) names.insert(fs::relative(e.path(), folder).string());
    return names;
  };
  const std::set<std::string> before = listing(dir.path);
  ASSERT_TRUE(io::write_gltf(r.value(), {}, dir.file("out/man.gltf")).ok());
  std::set<std::string> after = listing(dir.path);
  for (const std::string& name : before) after.erase(name);
  EXPECT_EQ(after, (std::set<std::string>{"out/man.gltf", "out/man.bin", "out/CesiumMan_img0.jpg"}));
  EXPECT_EQ(read_all(dir.path / "out" / "CesiumMan_img0.jpg"), read_all(data_path("cesiumman/CesiumMan_img0.jpg")));
  const json written = json::parse(read_all(dir.path / "out" / "man.gltf"));
  EXPECT_EQ(written["images"][0]["uri"], "CesiumMan_img0.jpg");
  // The output reads back with confinement on.
  EXPECT_TRUE(io::read_gltf(dir.file("out/man.gltf")).ok());
}

// ---- Limits ----

// A file truncated by another process while a reader holds its bytes (a batch baker fed a folder
// that is being rewritten): the bytes the reader parses are its own, read once, so nothing can end
// the process. They used to be a mapping of the file, and touching a page past the new end of the
// file raised SIGBUS. The BVH and glTF readers parse these bytes (io::FileBuffer); the same
// character loads from a file cut to nothing right after it was read.
TEST(HostileFiles, AFileTruncatedAfterItWasReadCannotCrashTheReader) {
  const fs::path file = fs::temp_directory_path() / ("chainshift_truncated_" + std::to_string(::getpid()) + ".bvh");
  fs::copy_file(data_path("cmu_01_01.bvh"), file, fs::copy_options::overwrite_existing);
  const std::string original = read_all(data_path("cmu_01_01.bvh"));
  {
    const io::FileBuffer bytes(file.string(), uint64_t{1} << 30);
    ASSERT_EQ(::truncate(file.c_str(), 0), 0);
    // Every page, after the cut.
    EXPECT_EQ(bytes.bytes().size(), original.size());
    EXPECT_TRUE(bytes.bytes() == original);
  }
  // And the same through a reader: the file is read, then cut, while the character is alive.
  fs::copy_file(data_path("cmu_01_01.bvh"), file, fs::copy_options::overwrite_existing);
  const Result<Character> c = io::read_bvh(file.string());
  ASSERT_TRUE(c.ok()) << c.error().what();
  ASSERT_EQ(::truncate(file.c_str(), 0), 0);
  EXPECT_GT(c.value().skeleton.joint_count(), 0);
  const Result<Character> empty = io::read_bvh(file.string());
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(std::string(empty.error().what()).rfind(file.string(), 0), 0u) << empty.error().what();
  fs::remove(file);
}

TEST(HostileLimits, ATwoGigabyteSparseGlbIsRefusedFromItsHeader) {
  TempDir dir;
  const uint64_t size = uint64_t{2} << 30;
  const double rss_before = peak_rss_mib();
  // All zeros: the 12-byte header's magic is wrong.
  const std::string zeros = dir.file("zeros.glb");
  std::ofstream(zeros).close();
  fs::resize_file(zeros, size);
  expect_refused("2 GB sparse .glb (zeros)", zeros, [&] { return io::read_gltf(zeros); }, {"bad magic"}, 50.0);
  // A valid header and JSON chunk, then a BIN chunk claiming the rest: over max_buffer_bytes.
  const std::string bin = dir.file("bin.glb");
  {
    const std::string text = R"({"asset":{"version":"2.0"}})";
    std::string head(12 + 8, '\0');
    const uint32_t length = static_cast<uint32_t>(size), json_length = 28;  // text padded to 4 bytes
    std::memcpy(head.data(), "glTF", 4);
    const uint32_t version = 2, json_type = 0x4E4F534A, bin_type = 0x004E4942;
    std::memcpy(head.data() + 4, &version, 4);
    std::memcpy(head.data() + 8, &length, 4);
    std::memcpy(head.data() + 12, &json_length, 4);
    std::memcpy(head.data() + 16, &json_type, 4);
    std::string padded = text + std::string(json_length - text.size(), ' ');
    const uint32_t bin_length = static_cast<uint32_t>(size - 12 - 8 - json_length - 8);
    std::string bin_head(8, '\0');
    std::memcpy(bin_head.data(), &bin_length, 4);
    std::memcpy(bin_head.data() + 4, &bin_type, 4);
    write_all(bin, head + padded + bin_head);
    fs::resize_file(bin, size);
  }
  expect_refused("2 GB sparse .glb (BIN chunk)", bin, [&] { return io::read_gltf(bin); }, {"BIN chunk", "LoadLimits::max_buffer_bytes"}, 50.0);
  // With the buffer limit raised, the file size limit (1 GiB by default) refuses it, still unread.
  io::LoadOptions big_buffers;
  big_buffers.limits.max_buffer_bytes = uint64_t{4} << 30;
  expect_refused("2 GB sparse .glb (file size)", bin, [&] { return io::read_gltf(bin, big_buffers); },
                 {"LoadLimits::max_file_bytes", std::to_string(size)}, 50.0);
  EXPECT_LT(peak_rss_mib() - rss_before, 64.0) << "the body was read";
}

TEST(HostileLimits, DataUrisAreMeasuredBeforeDecoding) {
  TempDir dir;
  // A real data URI (CesiumMan's buffer, base64): loads by default, refused under a lowered limit.
  const std::string bin = read_all(data_path("cesiumman/CesiumMan_data.bin"));
  static const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string b64;
  for (size_t i = 0; i < bin.size(); i += 3) {
    const uint32_t n = (static_cast<uint8_t>(bin[i]) << 16) | (i + 1 < bin.size() ? static_cast<uint8_t>(bin[i + 1]) << 8 : 0) |
                       (i + 2 < bin.size() ? static_cast<uint8_t>(bin[i + 2]) : 0);
    b64 += kB64[(n >> 18) & 63];
    b64 += kB64[(n >> 12) & 63];
    b64 += i + 1 < bin.size() ? kB64[(n >> 6) & 63] : '=';
    b64 += i + 2 < bin.size() ? kB64[n & 63] : '=';
  }
  const std::string uri = "data:application/octet-stream;base64," + b64;
  const std::string file = cesium_copy(dir.path / "m", [&](json& d) { d["buffers"][0]["uri"] = uri; });
  fs::remove(dir.path / "m" / "CesiumMan_data.bin");
  const Result<Character> ok = io::read_gltf(file);
  ASSERT_TRUE(ok.ok()) << ok.error().what();
  io::LoadOptions low;
  low.limits.max_data_uri_bytes = 100'000;  // the URI has 336 924 bytes
  expect_refused("data URI over a lowered limit", file, [&] { return io::read_gltf(file, low); },
                 {"LoadLimits::max_data_uri_bytes", std::to_string(uri.size()), "100000"}, 500.0);

  // The scan stays linear on escapes: a name of 4 M escaped characters (8 MB) loads.
  const std::string escapes = cesium_copy(dir.path / "e", [](json& d) { d["nodes"][0]["name"] = std::string(4'000'000, '\\'); });
  const auto start = std::chrono::steady_clock::now();
  const Result<Character> escaped = io::read_gltf(escapes);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(escaped.ok()) << escaped.error().what();
  std::printf("[hostile] a JSON string of 4 M escapes: loaded in %.1f ms\n", ms);
  EXPECT_LT(ms, 5000.0 * kTimeSlack);

  // A 500 MB data URI (a sparse file: the scan refuses it by length, before any parse or decode).
  const std::string huge = dir.file("huge.gltf");
  {
    std::ofstream out(huge, std::ios::binary);
    out << R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":1,"uri":"data:application/octet-stream;base64,)";
    out.seekp(500'000'000);
    out << R"("}]})";
  }
  const double rss_before = peak_rss_mib();
  expect_refused("500 MB data URI, default limit", huge, [&] { return io::read_gltf(huge); },
                 {"LoadLimits::max_data_uri_bytes", "268435456"}, 2000.0);
  // The read stops at the limit (256 MiB of the file read, block by block), nothing is decoded.
  EXPECT_LT(peak_rss_mib() - rss_before, 300.0);
}

std::string deep_bvh(int levels, bool end_site = true) {
  std::string s = "HIERARCHY\nROOT j0\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 1; i < levels; ++i) s += "JOINT j" + std::to_string(i) + "\n{\n OFFSET 0 1 0\n";
  if (end_site) s += "End Site\n{\n OFFSET 0 1 0\n}\n";
  for (int i = 1; i < levels; ++i) s += "}\n";
  s += "}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0\n";
  return s;
}

TEST(HostileLimits, ABvhNested100000LevelsIsRefusedQuickly) {
  TempDir dir;
  const std::string file = dir.file("deep.bvh");
  write_all(file, deep_bvh(100'000));
  expect_refused("BVH 100,000 levels (max_depth 1000)", file, [&] { return io::read_bvh(file); },
                 {"line ", "LoadLimits::max_depth", "1000"}, 1000.0);
  // Within a raised limit it loads: the parser keeps an explicit stack, no recursion.
  io::LoadOptions deep;
  deep.limits.max_depth = 200'000;
  deep.limits.max_joints = 200'000;
  const auto start = std::chrono::steady_clock::now();
  const Result<Character> r = io::read_bvh(file, deep);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(r.ok()) << r.error().what();
  EXPECT_EQ(r.value().skeleton.joint_count(), 100'001);
  std::printf("[hostile] BVH 100,000 levels with max_depth 200000: loaded in %.1f ms\n", ms);
}

TEST(HostileLimits, ABvhDeclaring10MillionFramesWithoutDataIsRefused) {
  TempDir dir;
  const std::string file = dir.file("frames.bvh");
  write_all(file, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 10000000\nFrame Time: 0.0083333\n");
  const double rss_before = peak_rss_mib();
  expect_refused("BVH Frames: 10000000, no channels", file, [&] { return io::read_bvh(file); },
                 {"line 11", "LoadLimits::max_frames", "10000000", "2000000"}, 50.0);
  // With channels and two rows, the declared count is refused as well, before any row is read.
  const std::string rows = dir.file("rows.bvh");
  write_all(rows, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {\n OFFSET 0 1 0\n }\n}\n"
                  "MOTION\nFrames: 10000000\nFrame Time: 0.0083333\n0 0 0\n1 1 1\n");
  expect_refused("BVH Frames: 10000000, two rows", rows, [&] { return io::read_bvh(rows); }, {"LoadLimits::max_frames"}, 50.0);
  EXPECT_LT(peak_rss_mib() - rss_before, 16.0);
  // Under the limit, a declared count that the rows do not fill is a note, and the rows count.
  io::LoadOptions many;
  many.limits.max_frames = 20'000'000;
  const Result<Character> r = io::read_bvh(rows, many);
  ASSERT_TRUE(r.ok()) << r.error().what();
  EXPECT_EQ(r.value().clips[0].frame_times.size(), 2u);
}

// The error says what kind of failure it is: a limit, the file system, or bad content.
TEST(HostileLimits, ErrorsCarryTheirKind) {
  TempDir dir;
  const std::string file = (dir.path / "frames.bvh").string();
  write_all(file, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n End Site\n {\n OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 10000000\nFrame Time: 0.0083333\n");
  const Result<Character> over = io::read_bvh(file);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code(), ErrorCode::kLimit) << over.error().what();
  const Result<Character> missing = io::load_character((dir.path / "nowhere.glb").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code(), ErrorCode::kIo) << missing.error().what();
  const std::string broken = (dir.path / "broken.bvh").string();
  write_all(broken, "HIERARCHY\nROOT\n");
  const Result<Character> bad = io::read_bvh(broken);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code(), ErrorCode::kInvalidInput) << bad.error().what();
}

// Lowered limits, each under the figures of the bundled files they are tried on (CesiumMan: 22
// nodes, 57 channels of 48 keys over 2 s; cesiumman_walk.bvh alike; Fox: 26 nodes, 83 keys).
struct LimitCase {
  const char* limit;
  std::function<void(io::LoadLimits&)> set;
};
const LimitCase kLimitCases[] = {
    {"max_file_bytes", [](io::LoadLimits& l) { l.max_file_bytes = 1000; }},
    {"max_buffer_bytes", [](io::LoadLimits& l) { l.max_buffer_bytes = 1000; }},
    {"max_joints", [](io::LoadLimits& l) { l.max_joints = 10; }},
    {"max_depth", [](io::LoadLimits& l) { l.max_depth = 3; }},
    {"max_channels", [](io::LoadLimits& l) { l.max_channels = 20; }},
    {"max_frames", [](io::LoadLimits& l) { l.max_frames = 10; }},
    {"max_duration_s", [](io::LoadLimits& l) { l.max_duration_s = 0.5; }},
    {"max_total_keys", [](io::LoadLimits& l) { l.max_total_keys = 1000; }},
};

// Every limit case that applies to `file` (BVH has no buffers and no key total) refuses it.
void expect_each_limit_refused(const std::string& file, bool bvh) {
  for (const LimitCase& c : kLimitCases) {
    const std::string limit = c.limit;
    if (bvh && (limit == "max_buffer_bytes" || limit == "max_total_keys")) continue;
    io::LoadOptions o;
    c.set(o.limits);
    expect_refused(fs::path(file).extension().string() + " " + limit, file, [&] { return io::load_character(file, o); },
                   {"LoadLimits::" + limit}, 500.0);
  }
}

TEST(HostileLimits, EveryBvhLimitIsSettable) {
  TempDir dir;
  const std::string file = dir.file("walk.bvh");
  fs::copy_file(data_path("cesiumman_walk.bvh"), file);  // 48 frames, 19 joints + End Sites
  expect_each_limit_refused(file, true);
  // At exactly the file's own figures it loads.
  const Character full = io::read_bvh(file).take();
  io::LoadOptions exact;
  exact.limits.max_joints = static_cast<size_t>(full.skeleton.joint_count());
  exact.limits.max_frames = full.clips[0].frame_times.size();
  exact.limits.max_file_bytes = fs::file_size(file);
  EXPECT_TRUE(io::read_bvh(file, exact).ok());
}

TEST(HostileLimits, EveryGltfLimitIsSettable) {
  TempDir dir;
  expect_each_limit_refused(cesium_copy(dir.path / "m"), false);
  // The same on a .glb (BIN chunk, nodes, animations).
  const std::string glb = dir.file("Fox.glb");
  fs::copy_file(data_path("Fox.glb"), glb);
  expect_each_limit_refused(glb, false);
}

TEST(HostileLimits, TheDefaultsLoadEveryBundledFile) {
  for (const std::string name : {"Fox.glb", "KayKit_Rig_Medium_MovementBasic.glb", "RobotExpressive.glb", "cesiumman_walk.bvh",
                                 "cmu_01_01.bvh", "fox_run.bvh", "rigify_basic_human_tpose_cm.glb", "rigify_human.glb",
                                 "cesiumman/CesiumMan.gltf", "kaykit_mannequin/manny_med_mod.gltf"}) {
    const Result<Character> r = io::load_character(data_path(name));
    EXPECT_TRUE(r.ok()) << name << ": " << r.error().what();
  }
}

// ---- Writing safely ----

// Runs `body` in a child process as user `nobody` (root ignores file permissions) and returns its
// exit code; `body` returns 0 for success.
int as_nobody(const std::function<int()>& body) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    if (setgid(65534) != 0 || setuid(65534) != 0) _exit(90);
    _exit(body());
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100 + WTERMSIG(status);
}

TEST(HostileWriting, AReadOnlyFolderGetsNoPartialFile) {
  TempDir dir;
  const Character man = io::read_gltf(data_path("cesiumman/CesiumMan.gltf")).take();
  const Character walk = io::read_bvh(data_path("cesiumman_walk.bvh")).take();
  fs::create_directories(dir.path / "ro");
  fs::permissions(dir.path / "ro", fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                       fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const std::string ro = (dir.path / "ro").string();
  const auto body = [&]() -> int {
    int failures = 0;
    for (const char* name : {"/man.glb", "/man.gltf"}) {
      const io::Status s = io::write_gltf(man, {}, ro + name);
      if (s.ok() || std::string(s.error().what()).rfind(ro + name, 0) != 0) failures |= 1;
    }
    const io::Status b = io::write_file_atomically(ro + "/walk.bvh", "HIERARCHY\n");
    if (b.ok() || std::string(b.error().what()).rfind(ro + "/walk.bvh", 0) != 0) failures |= 2;
    return failures;
  };
  if (getuid() == 0) {
    EXPECT_EQ(as_nobody(body), 0) << "as nobody: a write into a read-only folder succeeded or named no file";
  } else {
    EXPECT_EQ(body(), 0);
  }
  EXPECT_TRUE(fs::is_empty(dir.path / "ro"));
  EXPECT_GT(walk.skeleton.joint_count(), 0);
}

TEST(HostileWriting, AFullDiskGetsNoPartialFile) {
  TempDir dir;
  const std::string small = (dir.path / "small").string();
  const testing::SmallDisk disk(small, "128k");
  if (!disk.mounted()) GTEST_SKIP() << disk.why();
  const Character robot = io::read_gltf(data_path("RobotExpressive.glb")).take();  // 464 KB written
  const Character man = io::read_gltf(data_path("cesiumman/CesiumMan.gltf")).take();
  for (const std::string name : {"/robot.glb", "/robot.gltf"}) {
    const io::Status s = io::write_gltf(robot, {}, small + name);
    ASSERT_FALSE(s.ok()) << name;
    EXPECT_EQ(std::string(s.error().what()).rfind(small + name, 0), 0u) << s.error().what();
    EXPECT_TRUE(fs::is_empty(small)) << name;
  }
  const io::Status bvh = io::write_file_atomically(small + "/big.bvh", std::string(256 * 1024, 'x'));
  ASSERT_FALSE(bvh.ok());
  EXPECT_TRUE(fs::is_empty(small));
  // An output that fits is written, and the folder holds only it.
  ASSERT_TRUE(io::write_file_atomically(small + "/fits.bvh", "HIERARCHY\n").ok());
  EXPECT_EQ(read_all(small + "/fits.bvh"), "HIERARCHY\n");
  EXPECT_GT(man.skeleton.joint_count(), 0);
}

}  // namespace
}  // namespace chainshift
