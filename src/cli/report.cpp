// bake --report: quality figures, thumbnails and the HTML page (report.h).
#include "report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

#include "chainshift/io.h"
#include "chainshift/retarget.h"

#ifdef CHAINSHIFT_WITH_RENDER
#include "chainshift/gpu.h"
#include "chainshift/render.h"
#include "sheet.h"
#endif

namespace chainshift::cli {

namespace fs = std::filesystem;

// ---- Figures ----

namespace {

glm::vec3 position(const glm::mat4& m) { return glm::vec3(m[3]); }

glm::vec3 horizontal(const glm::vec3& v, const glm::vec3& up) { return v - up * glm::dot(v, up); }

// The target joint at the end of IK chain `chain` (its virtual end's control joint when it has one).
int chain_end_joint(const RetargetPlan& plan, const RetargetPlan::IkChain& chain) {
  return chain.virtual_control >= 0 ? plan.controls[chain.virtual_control].joint : plan.ik_joints[chain.first + chain.count - 1];
}

// The IK chain whose source end is `joint`; -1: none (a toe below an ankle).
int chain_of_source_joint(const RetargetPlan& plan, int joint) {
  for (size_t c = 0; c < plan.ik_chains.size(); ++c)
    if (plan.ik_chains[c].count > 0 && plan.ik_chains[c].source_end == joint) return static_cast<int>(c);
  return -1;
}

}  // namespace

ClipFigures measure_clip(const Skeleton& target_skeleton, const Rig& target, const ClipWork& work, const DenseClip& result,
                         const std::string& name) {
  const RetargetPlan& plan = work.plan;
  ClipFigures f;
  f.name = name;
  f.frames = result.frames;
  f.duration = result.frames > 1 ? result.times.back() - result.times.front() : 0.0f;
  if (result.frames <= 0) return f;
  const std::vector<glm::mat4> world = world_transforms(target_skeleton, result);
  const size_t nj = static_cast<size_t>(target_skeleton.joint_count());
  const float height = target.frame.height > 0.0f ? target.frame.height : 1.0f;
  const glm::vec3 up = plan.target_up;

  // Bone-length drift against the rest (bind) pose. Not the pelvis's link to its parent, nor any
  // above it: root motion moves the pelvis on purpose.
  // Nor a control joint's or an attached limb's link to its parent: they are placed, not rotated
  // (RobotExpressive's Foot.L hangs from the root).
  std::vector<std::uint8_t> moved_by_root(nj, 0);
  for (int j = plan.target_pelvis; j >= 0 && j < static_cast<int>(nj); j = target_skeleton.parents[j]) moved_by_root[j] = 1;
  for (const auto& c : plan.controls)
    if (c.joint >= 0 && c.joint < static_cast<int>(nj)) moved_by_root[c.joint] = 1;
  for (const auto& a : plan.attachments)
    if (a.joint >= 0 && a.joint < static_cast<int>(nj)) moved_by_root[a.joint] = 1;
  std::vector<int> bones;
  std::vector<float> rest_length(nj, 0.0f);
  for (size_t j = 0; j < nj; ++j) {
    const int p = target_skeleton.parents[j];
    if (p < 0 || moved_by_root[j]) continue;
    rest_length[j] = glm::length(position(target_skeleton.bind_world[j]) - position(target_skeleton.bind_world[p]));
    if (rest_length[j] >= 0.01f * height) bones.push_back(static_cast<int>(j));
  }
  double drift_sum = 0.0;
  int drift_joint = -1;
  for (int fr = 0; fr < result.frames; ++fr) {
    const glm::mat4* w = world.data() + static_cast<size_t>(fr) * nj;
    float frame_max = 0.0f;
    for (int j : bones) {
      const float length = glm::length(position(w[j]) - position(w[target_skeleton.parents[j]]));
      const float drift = std::abs(length / rest_length[j] - 1.0f);
      frame_max = std::max(frame_max, drift);
      if (drift > f.drift_max) {
        f.drift_max = drift;
        drift_joint = j;
      }
    }
    drift_sum += frame_max;
  }
  f.drift_mean = static_cast<float>(drift_sum / result.frames);
  if (drift_joint >= 0 && f.drift_max >= 1e-4f) f.drift_bone = target_skeleton.names[drift_joint];  // not a rounding error

  auto end_at = [&](int joint, int frame) { return position(world[static_cast<size_t>(frame) * nj + joint]); };

  // Per source foot: its contacts, and the target end that follows it over the same frames.
  std::vector<glm::vec4> goals;
  if (plants(plan, work.contacts)) goals = plant_targets(plan, work.frames, work.contacts);
  const size_t row = plant_row(plan);
  std::vector<int> foot_of_joint(static_cast<size_t>(plan.source_joints), -1);
  for (const FootContact& c : work.contacts) {
    if (c.joint < 0 || c.joint >= plan.source_joints || c.first < 0 || c.last >= result.frames || c.first > c.last) continue;
    int& k = foot_of_joint[c.joint];
    if (k < 0) {
      k = static_cast<int>(f.feet.size());
      FootFigures foot;
      foot.foot = c.name;
      const int chain = chain_of_source_joint(plan, c.joint);
      if (chain >= 0) foot.target_joint = target_skeleton.names[chain_end_joint(plan, plan.ik_chains[chain])];
      f.feet.push_back(foot);
    }
    FootFigures& foot = f.feet[k];
    ++foot.contacts;
    foot.contact_frames += c.last - c.first + 1;
    foot.source_slide = std::max(foot.source_slide, c.slide);
    const int chain = chain_of_source_joint(plan, c.joint);
    if (chain < 0) continue;
    const int end = chain_end_joint(plan, plan.ik_chains[chain]);
    const float slide = glm::length(horizontal(end_at(end, c.last) - end_at(end, c.first), up)) / height;
    foot.target_slide = std::max(foot.target_slide, slide);
    if (goals.empty()) continue;
    for (int fr = c.first; fr <= c.last; ++fr) {
      const glm::vec4 g = goals[static_cast<size_t>(fr) * row + chain];
      if (g.w < 0.999f) continue;
      const float d = glm::length(horizontal(end_at(end, fr) - glm::vec3(g), up)) / height;
      foot.goal_distance = std::max(foot.goal_distance, d);
    }
  }

  // The chart: each target leg's end height above the target floor, with its source foot's contacts.
  for (size_t c = 0; c < plan.ik_chains.size(); ++c) {
    const auto& chain = plan.ik_chains[c];
    if (!chain.leg || chain.count <= 0) continue;
    const int end = chain_end_joint(plan, chain);
    ClipFigures::Line line;
    line.name = target_skeleton.names[end];
    for (int fr = 0; fr < result.frames; ++fr) line.height.push_back((glm::dot(end_at(end, fr), up) - plan.target_floor) / height);
    for (const FootContact& contact : work.contacts)
      if (contact.first >= 0 && contact.last < result.frames && contact.first <= contact.last &&
          chain_of_source_joint(plan, contact.joint) == static_cast<int>(c))
        line.contacts.emplace_back(contact.first, contact.last);
    std::sort(line.contacts.begin(), line.contacts.end());
    f.lines.push_back(std::move(line));
  }
  return f;
}

std::vector<MappingRow> mapping_rows(const Rig& source, const Rig& target, const ChainMapping& mapping) {
  std::vector<MappingRow> rows;
  for (const ChainPair& p : mapping.pairs) {
    MappingRow row;
    row.target_chain = target.armature.chains[p.target_chain].name;
    if (p.source_chain >= 0) row.source_chain = source.armature.chains[p.source_chain].name;
    row.score = p.score;
    row.confidence = p.confidence;
    rows.push_back(row);
  }
  return rows;
}

std::vector<std::string> mapping_warnings(const Rig& source, const Rig& target, const ChainMapping& mapping) {
  std::vector<std::string> out;
  std::set<int> used;
  char number[32];
  for (const ChainPair& p : mapping.pairs) {
    const std::string& t = target.armature.chains[p.target_chain].name;
    if (p.source_chain < 0) {
      out.push_back("target chain '" + t + "' is unmatched: it keeps its rest pose");
      continue;
    }
    used.insert(p.source_chain);
    const std::string& s = source.armature.chains[p.source_chain].name;
    std::snprintf(number, sizeof(number), "%.3f", p.confidence);
    if (p.confidence < 0.0f)
      out.push_back("target chain '" + t + "' took source chain '" + s + "', whose best target is another chain (confidence " + number + ")");
    else if (p.confidence < kLowConfidence)
      out.push_back("low-confidence match: target chain '" + t + "' <- source chain '" + s + "' (confidence " + number + ")");
  }
  for (size_t c = 0; c < source.armature.chains.size(); ++c)
    if (!used.count(static_cast<int>(c)))
      out.push_back("source chain '" + source.armature.chains[c].name + "' drives no target chain");
  return out;
}

// ---- The page ----

namespace {

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string fixed(double value, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, value);
  return text;
}

std::string percent(double fraction) { return fixed(100.0 * fraction, 2) + " %"; }

std::string base_name(const std::string& path) { return fs::path(path).filename().string(); }

// At most `n` bytes of `text`, cut before a UTF-8 character, an ellipsis marking the cut.
std::string shorten(const std::string& text, size_t n) {
  if (text.size() <= n) return text;
  size_t end = n - 1;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
  return text.substr(0, end) + "\u2026";
}

const char* const kColors[] = {"#d9480f", "#1c7ed6", "#2b8a3e", "#862e9c", "#e67700", "#0b7285"};

// Per leg end: height above the floor over the clip's frames, contacts as bars below.
std::string chart_svg(const ClipFigures& clip) {
  if (clip.lines.empty() || clip.frames < 2) return "<p class=\"muted\">No legs to chart.</p>";
  const int width = 520, plot_left = 110, plot_right = 510, plot_top = 10, plot_bottom = 110;
  const int bar_height = 8, bars_top = plot_bottom + 18;
  const int height = bars_top + static_cast<int>(clip.lines.size()) * (bar_height + 4) + 18;
  float top = 0.05f;
  for (const auto& line : clip.lines)
    for (float h : line.height) top = std::max(top, h);
  float bottom = 0.0f;
  for (const auto& line : clip.lines)
    for (float h : line.height) bottom = std::min(bottom, h);
  auto x = [&](double frame) { return plot_left + (plot_right - plot_left) * frame / (clip.frames - 1); };
  auto y = [&](double h) { return plot_bottom - (plot_bottom - plot_top) * (h - bottom) / (top - bottom); };
  std::ostringstream s;
  s << "<svg class=\"chart\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 "
    << width << " " << height << "\" role=\"img\">";
  s << "<title>Foot height above the floor per frame, and the source's foot contacts</title>";
  s << "<rect x=\"" << plot_left << "\" y=\"" << plot_top << "\" width=\"" << plot_right - plot_left << "\" height=\""
    << plot_bottom - plot_top << "\" fill=\"#f8f9fa\" stroke=\"#ced4da\"/>";
  s << "<line x1=\"" << plot_left << "\" x2=\"" << plot_right << "\" y1=\"" << fixed(y(0.0), 1) << "\" y2=\"" << fixed(y(0.0), 1)
    << "\" stroke=\"#868e96\" stroke-dasharray=\"3 3\"/>";
  s << "<text x=\"" << plot_left - 4 << "\" y=\"" << fixed(y(top), 1) + "\" dy=\"4\" text-anchor=\"end\">" << fixed(top, 2) << "</text>";
  s << "<text x=\"" << plot_left - 4 << "\" y=\"" << fixed(y(0.0), 1) << "\" dy=\"4\" text-anchor=\"end\">0</text>";
  s << "<text x=\"" << plot_left << "\" y=\"" << plot_bottom + 12 << "\">0 s</text>";
  s << "<text x=\"" << plot_right << "\" y=\"" << plot_bottom + 12 << "\" text-anchor=\"end\">" << fixed(clip.duration, 2)
    << " s (" << clip.frames << " frames)</text>";
  for (size_t l = 0; l < clip.lines.size(); ++l) {
    const auto& line = clip.lines[l];
    const char* color = kColors[l % (sizeof kColors / sizeof kColors[0])];
    s << "<polyline fill=\"none\" stroke=\"" << color << "\" stroke-width=\"1.5\" points=\"";
    for (size_t fr = 0; fr < line.height.size(); ++fr) s << (fr ? " " : "") << fixed(x(static_cast<double>(fr)), 1) << "," << fixed(y(line.height[fr]), 1);
    s << "\"><title>" << escape(line.name) << "</title></polyline>";
    const int bar_y = bars_top + static_cast<int>(l) * (bar_height + 4);
    s << "<rect x=\"" << plot_left << "\" y=\"" << bar_y << "\" width=\"" << plot_right - plot_left << "\" height=\"" << bar_height
      << "\" fill=\"#f1f3f5\"/>";
    for (const auto& [first, last] : line.contacts)
      s << "<rect x=\"" << fixed(x(first), 1) << "\" y=\"" << bar_y << "\" width=\"" << fixed(std::max(1.0, x(last) - x(first)), 1)
        << "\" height=\"" << bar_height << "\" fill=\"" << color << "\"><title>" << escape(line.name) << ": contact, frames " << first
        << "-" << last << "</title></rect>";
    s << "<text x=\"" << plot_left - 4 << "\" y=\"" << bar_y + bar_height << "\" text-anchor=\"end\" fill=\"" << color << "\">"
      << escape(shorten(line.name, 18)) << "</text>";
  }
  s << "<text x=\"" << plot_left << "\" y=\"" << height - 4 << "\">contacts of the source foot (bars); lines: height in target heights</text>";
  s << "</svg>";
  return s.str();
}

const char kStyle[] = R"(
body { font: 14px/1.4 system-ui, sans-serif; margin: 16px 24px; color: #212529; background: #fff; }
h1 { font-size: 20px; margin: 0 0 4px; }
h2 { font-size: 16px; margin: 0 0 8px; }
h3 { font-size: 13px; margin: 8px 0 4px; color: #495057; }
.summary { color: #495057; margin-bottom: 16px; }
.job { border: 1px solid #dee2e6; border-radius: 6px; padding: 12px; margin-bottom: 16px; }
.job.failed { border-color: #e03131; }
.status { font-size: 12px; padding: 1px 6px; border-radius: 8px; margin-left: 6px; vertical-align: middle; }
.status.ok { background: #d3f9d8; color: #2b8a3e; }
.status.failed { background: #ffe3e3; color: #c92a2a; }
.status.notrun { background: #f1f3f5; color: #495057; }
.thumb { max-width: 100%; height: auto; border: 1px solid #e9ecef; display: block; }
.caption { color: #868e96; font-size: 12px; margin: 2px 0 8px; }
.cols { display: flex; flex-wrap: wrap; gap: 12px 28px; align-items: flex-start; }
.cols > div { max-width: 560px; }
table { border-collapse: collapse; font-size: 12px; }
th, td { text-align: left; padding: 2px 8px 2px 0; border-bottom: 1px solid #f1f3f5; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.low td, tr.unmatched td { color: #c92a2a; }
.warnings { color: #c92a2a; font-size: 12px; margin: 8px 0 0; padding-left: 18px; }
.error { color: #c92a2a; white-space: pre-wrap; }
.muted { color: #868e96; font-size: 12px; }
svg.chart text { font: 10px sans-serif; fill: #495057; }
)";

}  // namespace

std::string report_html(const std::vector<JobReport>& jobs, const ReportSummary& summary) {
  std::ostringstream s;
  s << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>chainshift bake report</title>\n<style>" << kStyle
    << "</style>\n</head>\n<body>\n";
  s << "<h1>chainshift bake report</h1>\n<p class=\"summary\">" << jobs.size() << " job" << (jobs.size() == 1 ? "" : "s");
  if (!summary.shard.empty()) s << " (shard " << escape(summary.shard) << " of " << summary.total_jobs << " jobs)";
  s << ": " << summary.succeeded << " succeeded, " << summary.failed << " failed";
  if (summary.not_run > 0) s << ", " << summary.not_run << " not run (interrupted by " << escape(summary.interrupted) << ")";
  s << "; format " << escape(summary.format) << ", on " << escape(summary.device) << ", " << fixed(summary.ms, 0) << " ms.</p>\n";
  for (const JobReport& job : jobs) {
    const char* status = job.ok ? "ok" : job.ran ? "failed" : "notrun";
    s << "<section class=\"job" << (job.ok ? "" : " failed") << "\" id=\"job-" << job.index << "\">\n";
    s << "<h2>Job " << job.index << ": " << escape(base_name(job.source)) << " &rarr; " << escape(base_name(job.target))
      << "<span class=\"status " << status << "\">" << (job.ok ? "ok" : job.ran ? "failed" : "not run") << "</span></h2>\n";
    s << "<p class=\"muted\">source " << escape(job.source) << " &middot; target " << escape(job.target);
    for (const std::string& out : job.outputs) s << " &middot; output " << escape(out);
    if (job.ran) s << " &middot; " << fixed(job.ms, 0) << " ms";
    s << "</p>\n";
    if (!job.ok) {
      s << "<p class=\"error\">" << escape(job.error) << "</p>\n</section>\n";
      continue;
    }
    if (!job.thumbnail.empty()) {
      s << "<img class=\"thumb\" src=\"" << escape(job.thumbnail) << "\" width=\"" << job.thumbnail_width << "\" height=\""
        << job.thumbnail_height << "\" alt=\"" << escape(job.thumbnail_caption) << "\">\n";
      s << "<p class=\"caption\">" << escape(job.thumbnail_caption) << "</p>\n";
    }
    s << "<div class=\"cols\">\n<div>\n<h3>Mapping</h3>\n<table class=\"mapping\">\n"
      << "<tr><th>target chain</th><th>source chain</th><th>score</th><th>confidence</th></tr>\n";
    for (const MappingRow& row : job.mapping) {
      const bool unmatched = row.source_chain.empty();
      const bool low = !unmatched && row.confidence < kLowConfidence;
      s << "<tr" << (unmatched ? " class=\"unmatched\"" : low ? " class=\"low\"" : "") << "><td>" << escape(row.target_chain) << "</td><td>"
        << (unmatched ? "&mdash; unmatched" : escape(row.source_chain)) << "</td><td class=\"num\">" << fixed(row.score, 3)
        << "</td><td class=\"num\">" << (unmatched ? "" : fixed(row.confidence, 3)) << "</td></tr>\n";
    }
    s << "</table>\n</div>\n";
    for (const ClipFigures& clip : job.clips) {
      s << "<div>\n<h3>Clip " << escape(clip.name) << ": " << clip.frames << " frames, " << fixed(clip.duration, 2) << " s</h3>\n";
      s << "<table class=\"figures\">\n<tr><td>bone-length drift, largest</td><td class=\"num\">" << percent(clip.drift_max) << "</td><td>"
        << escape(clip.drift_bone) << "</td></tr>\n<tr><td>bone-length drift, mean per frame</td><td class=\"num\">"
        << percent(clip.drift_mean) << "</td><td></td></tr>\n</table>\n";
      if (clip.feet.empty()) {
        s << "<p class=\"muted\">No foot contacts found on the source.</p>\n";
      } else {
        s << "<table class=\"feet\">\n<tr><th>source foot</th><th>target end</th><th>contacts</th><th>contact frames</th>"
          << "<th>source slide</th><th>target slide</th><th>to planting goal</th></tr>\n";
        for (const FootFigures& foot : clip.feet)
          s << "<tr><td>" << escape(foot.foot) << "</td><td>" << (foot.target_joint.empty() ? "&mdash;" : escape(foot.target_joint))
            << "</td><td class=\"num\">" << foot.contacts << "</td><td class=\"num\">" << foot.contact_frames << "</td><td class=\"num\">"
            << fixed(foot.source_slide, 4) << "</td><td class=\"num\">" << (foot.target_slide < 0 ? "&mdash;" : fixed(foot.target_slide, 4))
            << "</td><td class=\"num\">" << (foot.goal_distance < 0 ? "&mdash;" : fixed(foot.goal_distance, 4)) << "</td></tr>\n";
        s << "</table>\n<p class=\"muted\">Slide: the horizontal travel of the foot from the first to the last frame of a "
             "contact, the largest over its contacts, in heights of its character (the target end over the source's contact "
             "frames, planting's blend in and out included); to planting goal: the largest horizontal distance of the "
             "target end from where planting holds it, on the frames it is fully planted.</p>\n";
      }
      s << "</div>\n<div>\n<h3>Foot height, clip " << escape(clip.name) << "</h3>\n" << chart_svg(clip) << "\n</div>\n";
    }
    s << "</div>\n";
    if (!job.warnings.empty()) {
      s << "<ul class=\"warnings\">\n";
      for (const std::string& w : job.warnings) s << "<li>" << escape(w) << "</li>\n";
      s << "</ul>\n";
    }
    s << "</section>\n";
  }
  s << "</body>\n</html>\n";
  return s.str();
}

// ---- Writing ----

struct ReportWriter::Impl {
  fs::path dir;
  const RunInputs* inputs = nullptr;
  std::mutex render;  // one thumbnail at a time
#ifdef CHAINSHIFT_WITH_RENDER
  std::optional<gpu::Context> context;
#endif
};

ReportWriter::ReportWriter(const std::string& dir, const RunInputs& inputs) : impl_(std::make_unique<Impl>()) {
  impl_->dir = dir;
  impl_->inputs = &inputs;
  // The device first: without one nothing is made.
#ifdef CHAINSHIFT_WITH_RENDER
  gpu::ContextOptions options;
  options.graphics = true;
  options.pipeline_cache_path = default_pipeline_cache_path();
  Result<gpu::Context> context = gpu::Context::create(options);
  if (!context)
    throw Error(std::string("--report: the thumbnails are drawn by the preview renderer, which needs a Vulkan device with graphics: ") +
                context.error().what());
  impl_->context.emplace(std::move(context).take());
#else
  throw Error("--report: this chainshift was built without the preview renderer (it needs Vulkan, glslangValidator and libstb-dev "
              "at build time), which draws the report's thumbnails");
#endif
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (fs::exists(status) && !fs::is_directory(status))
    throw Error("--report " + dir + ": is a file, not a folder (give a folder for the report)");
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir, ec)) throw Error("--report " + dir + ": cannot create the report folder" + (ec ? ": " + ec.message() : ""));
  inputs.check_output((impl_->dir / "index.html").string(), "the report (--report)");
}

ReportWriter::~ReportWriter() = default;

void ReportWriter::thumbnail(const ThumbnailInput& in, JobReport* report) {
#ifdef CHAINSHIFT_WITH_RENDER
  constexpr int kFrames = 4, kCellWidth = 128, kCellHeight = 224;
  std::string stem = fs::path(in.source_file).stem().string() + "__" + fs::path(in.target_file).stem().string();
  if (stem.size() > 96) stem.resize(96);
  const std::string name = "job" + std::to_string(in.job) + "_" + file_safe(stem) + ".png";
  const std::string path = (impl_->dir / name).string();
  impl_->inputs->check_output(path, "a report thumbnail");
  PairScene scene;
  scene.source = in.source;
  scene.target = in.target;
  scene.source_rig = in.source_rig;
  scene.target_rig = in.target_rig;
  scene.work = in.work;
  scene.target_frames = in.result;
  scene.frames = spread_frames(in.work->frames.frames, kFrames);
  scene.cell_width = kCellWidth;
  scene.cell_height = kCellHeight;
  std::lock_guard lock(impl_->render);
  PairRenderer view(*impl_->context, scene);
  const render::ViewAngle views[1] = {render::ViewAngle::kThreeQuarter};
  const render::Image sheet = view.contact_sheet(views, "");
  render::write_png(path, sheet).take();
  report->thumbnail = name;
  report->thumbnail_width = sheet.width;
  report->thumbnail_height = sheet.height;
  std::string times;
  for (int k = 0; k < view.frames(); ++k) times += (k ? ", " : "") + fixed(view.time(k), 2) + " s";
  report->thumbnail_caption = "clip " + in.work->name + " at " + times + ": source (left) and target (right) of each pair, three-quarter view";
#else
  (void)in;
  (void)report;
#endif
}

std::string ReportWriter::write(const std::vector<JobReport>& jobs, const ReportSummary& summary) const {
  const std::string path = (impl_->dir / "index.html").string();
  io::write_file_atomically(path, report_html(jobs, summary)).take();
  return path;
}

}  // namespace chainshift::cli
