// BVH (Biovision hierarchy) reading and writing.
//
// Conventions (docs/method.md §0): the bind pose is the zero-rotation pose built from the OFFSETs; End Sites
// are leaf joints flagged end_site; position channels replace the OFFSET; rotation channels compose
// in the order listed, in degrees, R = R(c1) * R(c2) * R(c3); the local transform is T * R.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "bvh_internal.h"
#include "chainshift/io.h"
#include "io_util.h"

namespace chainshift::io {

namespace bvh_detail {

std::optional<AxisOrder> parse_axis_order(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  AxisOrder order{};
  bool seen[3] = {false, false, false};
  for (int i = 0; i < 3; ++i) {
    const char c = static_cast<char>(text[i] & ~0x20);  // upper case
    if (c < 'X' || c > 'Z') return std::nullopt;
    const int axis = c - 'X';
    if (seen[axis]) return std::nullopt;
    seen[axis] = true;
    order[i] = axis;
  }
  return order;
}

namespace {

glm::dquat axis_quat(int axis, double radians) {
  glm::dvec3 v(0.0);
  v[axis] = std::sin(0.5 * radians);
  return glm::dquat(std::cos(0.5 * radians), v.x, v.y, v.z);
}

// Element (row, column) of a GLM (column-major) matrix.
double at(const glm::dmat3& m, int row, int col) { return m[col][row]; }

}  // namespace

glm::dquat quat_from_euler(const glm::dvec3& angles, const AxisOrder& order) {
  return axis_quat(order[0], angles[0]) * axis_quat(order[1], angles[1]) * axis_quat(order[2], angles[2]);
}

glm::dvec3 euler_from_quat(const glm::dquat& q_in, const AxisOrder& order) {
  const double len = glm::length(q_in);
  const glm::dquat q = len > 0.0 ? q_in / len : glm::dquat(1.0, 0.0, 0.0, 0.0);
  const glm::dmat3 m = glm::mat3_cast(q);
  const int i = order[0], j = order[1], k = order[2];
  // Even permutations of XYZ (XYZ, YZX, ZXY) and odd ones differ only in the signs of the
  // off-diagonal terms of R_i(a) R_j(b) R_k(c).
  const double sign = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const double cos_b = std::hypot(at(m, i, i), at(m, i, j));
  const double b = std::atan2(sign * at(m, i, k), cos_b);
  // Near gimbal lock the last angle is ill-defined; fixing it at 0 and giving the first angle the
  // exact residual rotation keeps compose(decompose(q)) == q to rounding at every angle.
  const double c = cos_b > 1e-9 ? std::atan2(-sign * at(m, i, j), at(m, i, i)) : 0.0;
  const glm::dmat3 rest = glm::mat3_cast(axis_quat(j, b) * axis_quat(k, c));
  const glm::dmat3 first = m * glm::transpose(rest);  // = R_i(a)
  const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
  const double a = std::atan2(at(first, i2, i1), at(first, i1, i1));
  return {a, b, c};
}

}  // namespace bvh_detail

namespace {

using bvh_detail::AxisOrder;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
// Beyond this the input is rejected rather than trusted (the other limits are LoadLimits).
constexpr double kMaxMagnitude = 1e9;  // any OFFSET, position or angle value

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const unsigned char x = static_cast<unsigned char>(a[i]), y = static_cast<unsigned char>(b[i]);
    if (std::tolower(x) != std::tolower(y)) return false;
  }
  return true;
}

std::string quoted(std::string_view s) {
  constexpr size_t kMaxShown = 40;  // a garbage token can be the rest of a binary file
  std::string out = "'";
  for (size_t i = 0; i < s.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMaxShown) out += "...";
  return out + "'";
}

// ---------------------------------------------------------------------------------------------
// Reading

struct Token {
  std::string_view text;
  int line = 0;
};

// Whitespace-separated tokens; braces are tokens of their own even when glued to a word.
class Lexer {
 public:
  explicit Lexer(std::string_view text) : text_(text) {}

  const Token* peek() {
    if (!has_peeked_) {
      peeked_ = scan();
      has_peeked_ = true;
    }
    return peeked_ ? &*peeked_ : nullptr;
  }
  std::optional<Token> next() {
    peek();
    has_peeked_ = false;
    return peeked_;
  }
  int line() const { return line_; }
  size_t bytes_left() const { return text_.size() - pos_; }  // not yet scanned

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
  std::optional<Token> scan() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return std::nullopt;
    const size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != '{' && text_[pos_] != '}') ++pos_;
    }
    return Token{text_.substr(start, pos_ - start), line_};
  }

  std::string_view text_;
  size_t pos_ = 0;
  int line_ = 1;
  std::optional<Token> peeked_;
  bool has_peeked_ = false;
};

enum ChannelKind { kXpos, kYpos, kZpos, kXrot, kYrot, kZrot };
constexpr const char* kChannelNames[6] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};

struct ParsedJoint {
  std::string name;  // empty for End Sites until named after their parent
  int parent = -1;
  int line = 0;
  glm::dvec3 offset{0.0};
  bool has_offset = false;
  bool end_site = false;
  bool has_channels = false;
  std::vector<int> channels;  // ChannelKind, in listed order
  bool has_rotation = false;
  bool has_position = false;
};

class BvhParser {
 public:
  BvhParser(std::string path, std::string_view text, const LoadLimits& limits)
      : path_(std::move(path)), lex_(text), limits_(limits) {}

  Character parse() {
    parse_hierarchy();
    Character character;
    character.path = path_;
    character.format = FileFormat::kBvh;
    character.skeleton = build_skeleton();
    character.clips.push_back(parse_motion());
    character.notes = std::move(notes_);
    character.skeleton.validate(path_);
    return character;
  }

 private:
  [[noreturn]] void fail(int line, const std::string& problem) const {
    throw Error(path_ + ": line " + std::to_string(line) + ": " + problem);
  }

  std::string joint_label(int j) const {
    const ParsedJoint& joint = joints_[j];
    if (!joint.end_site) return "joint '" + joint.name + "'";
    return "End Site of '" + joints_[joint.parent].name + "'";
  }

  Token next_or_fail(const std::string& while_reading) {
    std::optional<Token> tok = lex_.next();
    if (!tok) fail(lex_.line(), "unexpected end of file " + while_reading);
    return *tok;
  }

  double parse_number(const Token& tok, const std::string& what) const {
    std::string_view s = tok.text;
    if (s.size() > 1 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value, std::chars_format::general);
    if (ec == std::errc::result_out_of_range && ptr == s.data() + s.size()) {
      // from_chars reports underflow and overflow alike; tiny values are zero, huge ones are rejected.
      const std::string copy(s);
      value = std::strtod(copy.c_str(), nullptr);
    } else if (ec != std::errc() || ptr != s.data() + s.size()) {
      fail(tok.line, what + ": " + quoted(tok.text) + " is not a number");
    }
    if (!std::isfinite(value)) fail(tok.line, what + ": " + quoted(tok.text) + " is not a finite number");
    if (std::abs(value) > kMaxMagnitude) fail(tok.line, what + ": " + quoted(tok.text) + " is out of range");
    return value;
  }

  long long parse_integer(const Token& tok, const std::string& what) const {
    long long value = 0;
    const char* end = tok.text.data() + tok.text.size();
    const auto [ptr, ec] = std::from_chars(tok.text.data(), end, value);
    if (ec != std::errc() || ptr != end) fail(tok.line, what + ": " + quoted(tok.text) + " is not an integer");
    return value;
  }

  // A ROOT / JOINT name: the rest of the keyword's line up to a brace (names may hold spaces).
  std::string parse_name(const Token& keyword) {
    std::string name;
    while (const Token* t = lex_.peek()) {
      if (t->line != keyword.line || t->text == "{" || t->text == "}") break;
      if (!name.empty()) name += ' ';
      name += t->text;
      lex_.next();
    }
    if (name.empty()) fail(keyword.line, std::string(keyword.text) + " without a name");
    const auto [it, inserted] = name_lines_.emplace(name, keyword.line);
    if (!inserted)
      fail(keyword.line, "duplicate joint name '" + name + "' (first at line " + std::to_string(it->second) + ")");
    return name;
  }

  void expect_open(int joint) {
    const Token tok = next_or_fail("after " + joint_label(joint) + " (expected '{')");
    if (tok.text != "{") fail(tok.line, "expected '{' after " + joint_label(joint) + ", found " + quoted(tok.text));
  }

  // Every limit is checked as the element is read: "line 12: ... (LoadLimits::max_depth)".
  [[noreturn]] void fail_limit_at(int line, const std::string& what, uint64_t value, uint64_t limit, const char* name) const {
    fail_limit(path_ + ": line " + std::to_string(line), what, value, limit, name);
  }

  int add_joint(std::string name, int parent, int line, bool end_site) {
    if (joints_.size() >= limits_.max_joints)
      fail_limit_at(line, "the joint count (End Sites included)", joints_.size() + 1, limits_.max_joints, "max_joints");
    ParsedJoint joint;
    joint.name = std::move(name);
    joint.parent = parent;
    joint.line = line;
    joint.end_site = end_site;
    joints_.push_back(std::move(joint));
    return static_cast<int>(joints_.size()) - 1;
  }

  void parse_offset(int j, const Token& keyword) {
    ParsedJoint& joint = joints_[j];
    if (joint.has_offset) fail(keyword.line, joint_label(j) + " has a second OFFSET");
    const std::string what = "OFFSET of " + joint_label(j);
    for (int c = 0; c < 3; ++c) joint.offset[c] = parse_number(next_or_fail("in " + what), what);
    joint.has_offset = true;
  }

  void parse_channels(int j, const Token& keyword) {
    if (joints_[j].end_site) fail(keyword.line, joint_label(j) + " cannot have CHANNELS");
    if (joints_[j].has_channels) fail(keyword.line, joint_label(j) + " has a second CHANNELS line");
    const std::string what = "CHANNELS of " + joint_label(j);
    const Token count_tok = next_or_fail("in " + what);
    const long long count = parse_integer(count_tok, what);
    if (count < 0 || count > 6) fail(count_tok.line, what + ": count " + std::to_string(count) + " (expected 0 to 6)");
    ParsedJoint& joint = joints_[j];
    joint.has_channels = true;
    for (long long c = 0; c < count; ++c) {
      const Token tok = next_or_fail("in " + what);
      int kind = -1;
      for (int k = 0; k < 6; ++k)
        if (iequals(tok.text, kChannelNames[k])) kind = k;
      if (kind < 0) fail(tok.line, what + ": unknown channel " + quoted(tok.text));
      if (std::find(joint.channels.begin(), joint.channels.end(), kind) != joint.channels.end())
        fail(tok.line, what + ": channel " + quoted(tok.text) + " listed twice");
      joint.channels.push_back(kind);
      (kind >= kXrot ? joint.has_rotation : joint.has_position) = true;
    }
    // Motion columns follow the order in which CHANNELS lines appear in the file.
    channel_order_.push_back(j);
    channel_count_ += joint.channels.size();
    if (channel_count_ > limits_.max_channels)
      fail_limit_at(keyword.line, "the channel count", channel_count_, limits_.max_channels, "max_channels");
  }

  void parse_hierarchy() {
    const std::optional<Token> first = lex_.next();
    if (!first) fail(lex_.line(), "empty file (missing HIERARCHY)");
    if (!iequals(first->text, "HIERARCHY")) fail(first->line, "missing HIERARCHY (found " + quoted(first->text) + ")");
    // An explicit stack rather than recursion: a hostile file may nest arbitrarily deep.
    std::vector<int> open;
    while (true) {
      if (open.empty()) {
        const std::optional<Token> tok = lex_.next();
        if (!tok) fail(lex_.line(), joints_.empty() ? "no ROOT joint and no MOTION section" : "missing MOTION section");
        if (iequals(tok->text, "ROOT")) {
          if (!joints_.empty()) fail(tok->line, "a second ROOT: only one root joint is supported");
          const int j = add_joint(parse_name(*tok), -1, tok->line, false);
          expect_open(j);
          open.push_back(j);
        } else if (iequals(tok->text, "MOTION")) {
          if (joints_.empty()) fail(tok->line, "MOTION before any ROOT: the file has no joints");
          return;
        } else if (tok->text == "}") {
          fail(tok->line, "unbalanced '}'");
        } else {
          fail(tok->line, "unknown keyword " + quoted(tok->text) + (joints_.empty() ? " (expected ROOT)" : " (expected MOTION)"));
        }
        continue;
      }
      const int j = open.back();
      const Token tok = next_or_fail("inside " + joint_label(j) + " (missing '}')");
      if (iequals(tok.text, "OFFSET")) {
        parse_offset(j, tok);
      } else if (iequals(tok.text, "CHANNELS")) {
        parse_channels(j, tok);
      } else if (iequals(tok.text, "JOINT") || iequals(tok.text, "End")) {
        if (joints_[j].end_site) fail(tok.line, joint_label(j) + " cannot have children");
        int child;
        if (iequals(tok.text, "JOINT")) {
          child = add_joint(parse_name(tok), j, tok.line, false);
        } else {
          const Token site = next_or_fail("after 'End' in " + joint_label(j));
          if (!iequals(site.text, "Site")) fail(site.line, "expected 'End Site', found 'End " + std::string(site.text) + "'");
          child = add_joint("", j, tok.line, true);
        }
        expect_open(child);
        open.push_back(child);
        if (open.size() - 1 > limits_.max_depth)
          fail_limit_at(tok.line, "the hierarchy depth of " + joint_label(child), open.size() - 1, limits_.max_depth, "max_depth");
      } else if (tok.text == "}") {
        if (!joints_[j].has_offset) fail(tok.line, joint_label(j) + " has no OFFSET");
        open.pop_back();
      } else if (iequals(tok.text, "MOTION") || iequals(tok.text, "ROOT")) {
        fail(tok.line, quoted(tok.text) + " inside " + joint_label(j) + ": missing '}'");
      } else {
        fail(tok.line, "unknown keyword " + quoted(tok.text) + " in " + joint_label(j));
      }
    }
  }

  Skeleton build_skeleton() {
    // End Sites are named after their parent once every real name is known, so a later JOINT
    // called "<parent>_end" cannot collide with a generated name.
    std::unordered_set<std::string> used;
    for (const ParsedJoint& joint : joints_)
      if (!joint.end_site) used.insert(joint.name);
    for (ParsedJoint& joint : joints_) {
      if (!joint.end_site) continue;
      const std::string base = joints_[joint.parent].name + "_end";
      std::string name = base;
      for (int n = 2; used.count(name); ++n) name = base + std::to_string(n);
      used.insert(name);
      joint.name = name;
    }

    Skeleton s;
    const size_t n = joints_.size();
    resize_joint_tables(s, n);
    std::vector<glm::dvec3> world(n);
    for (size_t j = 0; j < n; ++j) {
      const ParsedJoint& joint = joints_[j];
      s.names[j] = joint.name;
      s.parents[j] = joint.parent;
      s.rest_local[j].translation = glm::vec3(joint.offset);
      world[j] = (joint.parent < 0 ? glm::dvec3(0.0) : world[joint.parent]) + joint.offset;
      // The bind pose has no rotation, so bind and offset matrices are exact translations.
      s.bind_world[j] = glm::translate(glm::mat4(1.0f), glm::vec3(world[j]));
      s.offset[j] = glm::translate(glm::mat4(1.0f), glm::vec3(-world[j]));
      s.deforms[j] = joint.end_site ? 0 : 1;
      s.end_site[j] = joint.end_site ? 1 : 0;
    }
    s.node_local = s.rest_local;
    s.has_meshes = false;
    return s;
  }

  // Parses "Key:" followed by a value token, or "Key:value" glued.
  Token keyed_value(std::string_view key, const std::string& what) {
    const Token tok = next_or_fail("in MOTION (expected '" + std::string(key) + "')");
    if (tok.text.size() < key.size() || !iequals(tok.text.substr(0, key.size()), key))
      fail(tok.line, "expected '" + std::string(key) + "' in MOTION, found " + quoted(tok.text));
    if (tok.text.size() > key.size()) return Token{tok.text.substr(key.size()), tok.line};
    return next_or_fail("after '" + what + "'");
  }

  Clip parse_motion() {
    const Token frames_tok = keyed_value("Frames:", "Frames:");
    const long long declared = parse_integer(frames_tok, "Frames");
    if (declared < 0) fail(frames_tok.line, "negative frame count " + std::to_string(declared));
    if (static_cast<unsigned long long>(declared) > limits_.max_frames)
      fail_limit_at(frames_tok.line, "the frame count ('Frames:')", static_cast<uint64_t>(declared), limits_.max_frames, "max_frames");
    const Token frame_word = next_or_fail("in MOTION (expected 'Frame Time:')");
    if (!iequals(frame_word.text, "Frame"))
      fail(frame_word.line, "expected 'Frame Time:' in MOTION, found " + quoted(frame_word.text));
    const Token time_tok = keyed_value("Time:", "Frame Time:");
    const double frame_time = parse_number(time_tok, "Frame Time");
    if (!(frame_time > 0.0)) fail(time_tok.line, "Frame Time " + std::string(time_tok.text) + " is not positive");

    // One output channel per animated joint property.
    Clip clip;
    size_t width = 0;
    std::vector<int> rotation_channel(joints_.size(), -1), translation_channel(joints_.size(), -1);
    for (int j : channel_order_) {
      width += joints_[j].channels.size();
      if (joints_[j].has_rotation) {
        rotation_channel[j] = static_cast<int>(clip.channels.size());
        clip.channels.push_back(Channel{j, ChannelPath::kRotation, Interpolation::kLinear, {}, {}});
      }
      if (joints_[j].has_position) {
        translation_channel[j] = static_cast<int>(clip.channels.size());
        clip.channels.push_back(Channel{j, ChannelPath::kTranslation, Interpolation::kLinear, {}, {}});
      }
    }

    // Rows are lines: a short or long row is reported with its frame instead of silently shifting
    // every later value. Storage grows with the rows actually present, never with "Frames:".
    std::vector<double> row(width);
    long long present = 0;
    // Room for the rows the rest of the text can hold (a value takes two bytes at least: a digit
    // and a separator), never more than declared: the keys grow in place rather than by doubling,
    // and a 'Frames:' larger than the file reserves nothing the file does not back.
    if (width > 0) {
      const size_t rows = std::min<size_t>(static_cast<size_t>(declared), lex_.bytes_left() / (2 * width));
      for (Channel& ch : clip.channels) ch.values.reserve(rows * (ch.path == ChannelPath::kRotation ? 4 : 3));
    }
    while (const Token* first = lex_.peek()) {
      const int line = first->line;
      const std::string what = "frame " + std::to_string(present);
      if (width == 0) fail(line, what + ": motion values present but no joint has CHANNELS");
      size_t count = 0;
      while (const Token* t = lex_.peek()) {
        if (t->line != line) break;
        const Token tok = *lex_.next();
        if (count < width) row[count] = parse_number(tok, what);
        ++count;
      }
      if (count != width)
        fail(line, what + ": expected " + std::to_string(width) + " values, found " + std::to_string(count));
      if (static_cast<unsigned long long>(present) >= limits_.max_frames)
        fail_limit_at(line, "the count of motion rows", static_cast<uint64_t>(present) + 1, limits_.max_frames, "max_frames");
      append_frame(row, rotation_channel, translation_channel, clip);
      ++present;
    }

    // Without channels there are no rows to count; the declared count is all there is.
    const long long frames = width == 0 ? declared : present;
    if (static_cast<double>(frames) * frame_time > limits_.max_duration_s)
      fail(time_tok.line, std::to_string(frames) + " frames of " + std::string(time_tok.text) + " s last " +
                              std::to_string(static_cast<double>(frames) * frame_time) + " s, over the limit of " +
                              std::to_string(limits_.max_duration_s) + " s (LoadLimits::max_duration_s)");
    if (width > 0 && present != declared)
      notes_.push_back(path_ + ": 'Frames: " + std::to_string(declared) + "' but " + std::to_string(present) +
                       " complete motion rows are present; using " + std::to_string(present));

    clip.name = std::filesystem::path(path_).stem().string();
    clip.frame_times.resize(static_cast<size_t>(frames));
    for (long long k = 0; k < frames; ++k) {
      clip.frame_times[k] = static_cast<float>(static_cast<double>(k) * frame_time);
      if (k > 0 && !(clip.frame_times[k] > clip.frame_times[k - 1]))
        fail(time_tok.line, "Frame Time " + std::string(time_tok.text) + " is too small to tell " +
                                std::to_string(frames) + " frames apart");
    }
    clip.duration = static_cast<float>(static_cast<double>(frames) * frame_time);
    if (!std::isfinite(clip.duration)) fail(time_tok.line, "Frame Time " + std::string(time_tok.text) + " is out of range");
    if (frames == 0) {
      clip.channels.clear();  // a channel without keys has nothing to sample
    } else {
      for (Channel& ch : clip.channels) ch.times = clip.frame_times;
    }
    return clip;
  }

  void append_frame(const std::vector<double>& row, const std::vector<int>& rotation_channel,
                    const std::vector<int>& translation_channel, Clip& clip) const {
    size_t col = 0;
    for (int j : channel_order_) {
      const ParsedJoint& joint = joints_[j];
      glm::dquat q(1.0, 0.0, 0.0, 0.0);
      // Components a partial position set leaves out keep the OFFSET's value.
      glm::dvec3 position = joint.offset;
      for (size_t c = 0; c < joint.channels.size(); ++c, ++col) {
        const int kind = joint.channels[c];
        if (kind >= kXrot)
          q = q * glm::dquat(std::cos(0.5 * row[col] * kDegToRad),
                             glm::dvec3(kind == kXrot, kind == kYrot, kind == kZrot) *
                                 std::sin(0.5 * row[col] * kDegToRad));
        else
          position[kind] = row[col];
      }
      if (rotation_channel[j] >= 0) {
        const glm::quat f(glm::normalize(q));
        std::vector<float>& v = clip.channels[rotation_channel[j]].values;
        v.insert(v.end(), {f.x, f.y, f.z, f.w});
      }
      if (translation_channel[j] >= 0) {
        const glm::vec3 p(position);
        std::vector<float>& v = clip.channels[translation_channel[j]].values;
        v.insert(v.end(), {p.x, p.y, p.z});
      }
    }
  }

  std::string path_;
  Lexer lex_;
  const LoadLimits& limits_;
  std::vector<ParsedJoint> joints_;
  std::vector<int> channel_order_;  // joints in the order of their CHANNELS lines
  size_t channel_count_ = 0;
  std::unordered_map<std::string, int> name_lines_;
  std::vector<std::string> notes_;
};

// ---------------------------------------------------------------------------------------------
// Writing

void append_number(std::string& out, double v) {
  if (std::abs(v) < 1e-12) v = 0.0;  // no "-0" or "1e-17" rounding residue in the file
  // 9 significant digits (exact for floats), the text printf's "%.9g" gives, at a fraction of its
  // cost (number formatting was most of a BVH bake's time).
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
  out.append(buf, r.ptr);
}

void append_indent(std::string& out, size_t depth) {
  constexpr size_t kMaxIndent = 64;  // keeps a pathological deep chain from growing the file quadratically
  out.append(std::min(depth, kMaxIndent), '\t');
}

// BVH names are single tokens without braces; anything else would not read back.
std::vector<std::string> bvh_names(const Skeleton& skeleton) {
  std::vector<std::string> names(skeleton.names.size());
  std::unordered_set<std::string> used;
  for (size_t j = 0; j < names.size(); ++j) {
    std::string name = skeleton.names[j];
    for (char& c : name) {
      const unsigned char u = static_cast<unsigned char>(c);
      if (u <= 0x20 || u == 0x7f || c == '{' || c == '}') c = '_';
    }
    if (name.empty()) name = "joint" + std::to_string(j);
    const std::string base = name;
    for (int n = 2; used.count(name); ++n) name = base + "_" + std::to_string(n);
    used.insert(name);
    names[j] = name;
  }
  return names;
}

// W_anc of one frame split into translation, rotation and a uniform scale.
struct AncestorFrame {
  glm::dvec3 translation{0.0};
  glm::dquat rotation{1.0, 0.0, 0.0, 0.0};
  double scale = 1.0;
};

std::optional<AncestorFrame> split_ancestor(const glm::mat4& m_in) {
  const glm::dmat4 m(m_in);
  AncestorFrame a;
  glm::dvec3 c[3] = {glm::dvec3(m[0]), glm::dvec3(m[1]), glm::dvec3(m[2])};
  const double l0 = glm::length(c[0]), l1 = glm::length(c[1]), l2 = glm::length(c[2]);
  const double s = (l0 + l1 + l2) / 3.0;
  constexpr double kTol = 1e-4;
  if (!(s > 0.0) || !std::isfinite(s)) return std::nullopt;
  if (std::abs(l0 - s) > kTol * s || std::abs(l1 - s) > kTol * s || std::abs(l2 - s) > kTol * s) return std::nullopt;
  for (auto& v : c) v /= s;
  if (std::abs(glm::dot(c[0], c[1])) > kTol || std::abs(glm::dot(c[0], c[2])) > kTol ||
      std::abs(glm::dot(c[1], c[2])) > kTol || glm::dot(glm::cross(c[0], c[1]), c[2]) < 0.0)
    return std::nullopt;  // shear or a mirror: not a rotation times a uniform scale
  a.scale = std::abs(s - 1.0) < 1e-6 ? 1.0 : s;
  a.rotation = glm::normalize(glm::quat_cast(glm::dmat3(c[0], c[1], c[2])));
  a.translation = glm::dvec3(m[3]);
  return a;
}

// Picks the Euler triple for q that lies nearest the previous frame's (either of the two equivalent
// triples, each angle unwrapped by whole turns), so curves in other tools do not jump by 360°.
glm::dvec3 continuous_euler(const glm::dquat& q, const AxisOrder& order, const glm::dvec3* previous) {
  const glm::dvec3 primary = bvh_detail::euler_from_quat(q, order);
  if (!previous) return primary;
  auto unwrap = [&](glm::dvec3 e) {
    for (int i = 0; i < 3; ++i) e[i] += 2.0 * kPi * std::round(((*previous)[i] - e[i]) / (2.0 * kPi));
    return e;
  };
  const glm::dvec3 a = unwrap(primary);
  const glm::dvec3 b = unwrap(glm::dvec3(primary.x + kPi, kPi - primary.y, primary.z + kPi));
  const auto distance = [&](const glm::dvec3& e) {
    return std::abs(e.x - previous->x) + std::abs(e.y - previous->y) + std::abs(e.z - previous->z);
  };
  return distance(b) < distance(a) ? b : a;
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool finite(const glm::quat& q) {
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w);
}

std::string write_bvh_text(const Skeleton& skeleton, const DenseClip& dense, const std::string& out_path,
                           const BvhWriteOptions& options) {
  const auto fail = [&](const std::string& problem) { throw Error(out_path + ": " + problem); };
  const int n = skeleton.joint_count();
  if (n == 0) fail("skeleton has no joints");
  skeleton.validate(out_path);
  const int frames = dense.frames;
  if (frames < 0 || dense.joints != n || dense.local.size() != static_cast<size_t>(frames) * n ||
      dense.times.size() != static_cast<size_t>(frames))
    fail("frames do not match the skeleton (" + std::to_string(dense.joints) + " joints per frame, skeleton has " +
         std::to_string(n) + ")");
  if (!dense.ancestor_world.empty() && dense.ancestor_world.size() != static_cast<size_t>(frames))
    fail("ancestor transforms do not match the frame count");
  const std::optional<AxisOrder> order = bvh_detail::parse_axis_order(options.rotation_order);
  if (!order) fail("rotation order '" + options.rotation_order + "' is not a permutation of X, Y, Z");

  double frame_time = 1.0 / 30.0;
  if (options.frame_time != 0.0f) {
    if (!(options.frame_time > 0.0f) || !std::isfinite(options.frame_time)) fail("frame time must be positive");
    frame_time = options.frame_time;
  } else if (frames >= 2) {
    // The mean spacing: BVH frames are uniform, and the mean keeps the duration where float times jitter.
    frame_time = (static_cast<double>(dense.times.back()) - dense.times.front()) / (frames - 1);
    if (!(frame_time > 0.0) || !std::isfinite(frame_time)) fail("frame times are not increasing");
  }

  // The BVH root absorbs W_anc: its rotation goes into the root, a uniform scale into every length.
  const auto ancestor_at = [&](int f) -> const glm::mat4& {
    return dense.ancestor_world.empty() ? skeleton.ancestor_world : dense.ancestor_world[f];
  };
  std::vector<AncestorFrame> ancestors(std::max(frames, 1));
  for (int f = 0; f < std::max(frames, 1); ++f) {
    const std::optional<AncestorFrame> a = split_ancestor(frames == 0 ? skeleton.ancestor_world : ancestor_at(f));
    if (!a) fail("frame " + std::to_string(f) + ": the transform above the root has a non-uniform scale, shear or mirror");
    ancestors[f] = *a;
  }
  const double scale = ancestors[0].scale;
  for (int f = 1; f < frames; ++f)
    if (std::abs(ancestors[f].scale - scale) > 1e-5 * scale)
      fail("frame " + std::to_string(f) + ": the scale above the root changes over the clip");
  const std::optional<AncestorFrame> rest_ancestor = split_ancestor(skeleton.ancestor_world);
  if (!rest_ancestor) fail("the rest transform above the root has a non-uniform scale, shear or mirror");

  std::vector<std::vector<int>> children(n);
  for (int j = 1; j < n; ++j) children[skeleton.parents[j]].push_back(j);
  for (int j = 0; j < n; ++j)
    if (skeleton.end_site[j] && (j == 0 || !children[j].empty()))
      fail("joint '" + skeleton.names[j] + "': an End Site must be a leaf below the root");
  const std::vector<std::string> names = bvh_names(skeleton);

  // Size for the "animated translation" test, in world units.
  double size = rest_height(skeleton);
  if (!(size > 0.0)) {
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
    for (int j = 0; j < n; ++j) {
      lo = glm::min(lo, glm::vec3(skeleton.bind_world[j][3]));
      hi = glm::max(hi, glm::vec3(skeleton.bind_world[j][3]));
    }
    const glm::vec3 extent = hi - lo;
    size = std::max({extent.x, extent.y, extent.z});
  }
  if (!(size > 0.0)) size = 1.0;

  // How far each joint's translation strays from its rest value over the clip (local units).
  std::vector<double> deviation(n, 0.0);
  for (int f = 0; f < frames; ++f) {
    const std::span<const Transform> local = dense.frame(f);
    for (int j = 0; j < n; ++j) {
      if (!finite(local[j].translation) || !finite(local[j].rotation))
        fail("frame " + std::to_string(f) + ", joint '" + skeleton.names[j] + "': non-finite transform");
      deviation[j] = std::max(deviation[j], static_cast<double>(glm::length(local[j].translation -
                                                                             skeleton.rest_local[j].translation)));
    }
  }
  std::vector<std::uint8_t> positions(n, 0);
  if (options.positions == BvhWriteOptions::Positions::kAnimated) {
    // A dropped translation shifts every descendant too, so the drops are budgeted along each path
    // from the root, not per joint: exporters (Blender) key every joint with ~3e-7-of-height noise,
    // which summed over a six-joint chain would pass 1e-6. The budget bounds the drift of any joint.
    const double budget = 0.5e-6 * size / rest_ancestor->scale;
    std::vector<double> drift(n, 0.0);
    for (int j = 0; j < n; ++j) {
      const double above = j == 0 ? 0.0 : drift[skeleton.parents[j]];
      if (j == 0 || (!skeleton.end_site[j] && above + deviation[j] > budget)) {
        positions[j] = !skeleton.end_site[j];
        drift[j] = above;
      } else {
        drift[j] = above + deviation[j];
      }
    }
  } else {
    for (int j = 0; j < n; ++j)
      positions[j] = !skeleton.end_site[j] && (j == 0 || options.positions == BvhWriteOptions::Positions::kAll);
  }

  // Depth-first order, children in index order: the reader gives the joints back in this order.
  std::vector<int> dfs;
  dfs.reserve(n);
  {
    std::vector<int> stack{0};
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      dfs.push_back(j);
      for (auto it = children[j].rbegin(); it != children[j].rend(); ++it) stack.push_back(*it);
    }
  }
  if (static_cast<int>(dfs.size()) != n) fail("skeleton has more than one root");

  std::string out;
  out.reserve(4096 + static_cast<size_t>(frames) * n * 40);
  const auto append_vec = [&](const glm::dvec3& v) {
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      append_number(out, v[c]);
    }
  };
  const char axis_letter[3] = {'X', 'Y', 'Z'};

  // End Site for a leaf that is not one: continue its incoming bone (at bind pose, in its own frame)
  // by a quarter of its length, so viewers draw the last bone. In rest world units.
  const auto tip_offset = [&](int j) {
    glm::dvec3 dir(0.0);
    double length = 0.0;
    for (int a = j; a > 0 && length == 0.0; a = skeleton.parents[a]) {
      const glm::dvec3 bone = glm::dvec3(skeleton.bind_world[a][3]) - glm::dvec3(skeleton.bind_world[skeleton.parents[a]][3]);
      const double l = glm::length(bone);
      if (l > 1e-9 * size) {
        dir = bone / l;
        length = a == j ? 0.25 * l : 0.02 * size;
      }
    }
    if (length == 0.0) {
      dir = glm::dvec3(0.0, 1.0, 0.0);
      length = 0.02 * size;
    }
    const glm::dquat world_rotation(Transform::from_matrix(skeleton.bind_world[j]).rotation);
    return glm::inverse(world_rotation) * (dir * length);
  };

  out += "HIERARCHY\n";
  {
    // (joint, next child index) pairs: an explicit stack, as in the reader.
    std::vector<std::pair<int, size_t>> stack{{0, 0}};
    while (!stack.empty()) {
      auto& [j, next_child] = stack.back();
      const size_t depth = stack.size() - 1;
      if (next_child == 0) {
        append_indent(out, depth);
        if (skeleton.end_site[j]) {
          out += "End Site\n";
        } else {
          out += j == 0 ? "ROOT " : "JOINT ";
          out += names[j];
          out += '\n';
        }
        append_indent(out, depth);
        out += "{\n";
        append_indent(out, depth + 1);
        out += "OFFSET";
        glm::dvec3 offset(skeleton.rest_local[j].translation);
        offset = j == 0 ? rest_ancestor->translation +
                              rest_ancestor->scale * (rest_ancestor->rotation * offset)
                        : scale * offset;
        append_vec(offset);
        out += '\n';
        if (!skeleton.end_site[j]) {
          append_indent(out, depth + 1);
          out += positions[j] ? "CHANNELS 6 Xposition Yposition Zposition" : "CHANNELS 3";
          for (int axis : *order) {
            out += ' ';
            out += axis_letter[axis];
            out += "rotation";
          }
          out += '\n';
        }
      }
      if (next_child < children[j].size()) {
        const int child = children[j][next_child++];
        stack.emplace_back(child, 0);  // invalidates j / next_child; the loop re-reads them
        continue;
      }
      if (children[j].empty() && !skeleton.end_site[j]) {
        append_indent(out, depth + 1);
        out += "End Site\n";
        append_indent(out, depth + 1);
        out += "{\n";
        append_indent(out, depth + 2);
        out += "OFFSET";
        append_vec(scale * tip_offset(j) / rest_ancestor->scale);
        out += '\n';
        append_indent(out, depth + 1);
        out += "}\n";
      }
      append_indent(out, depth);
      out += "}\n";
      stack.pop_back();
    }
  }

  out += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: ";
  append_number(out, frame_time);
  out += '\n';
  std::vector<glm::dvec3> previous(n);
  for (int f = 0; f < frames; ++f) {
    const std::span<const Transform> local = dense.frame(f);
    const AncestorFrame& anc = ancestors[f];
    bool first_value = true;
    const auto value = [&](double v) {
      if (!first_value) out += ' ';
      first_value = false;
      append_number(out, v);
    };
    for (int j : dfs) {
      if (skeleton.end_site[j]) continue;
      glm::dvec3 t(local[j].translation);
      glm::dquat q(glm::dquat(local[j].rotation));
      if (j == 0) {
        t = anc.translation + anc.scale * (anc.rotation * t);
        q = anc.rotation * q;
      } else {
        t *= scale;
      }
      if (positions[j])
        for (int c = 0; c < 3; ++c) value(t[c]);
      const glm::dvec3 e = continuous_euler(q, *order, f > 0 ? &previous[j] : nullptr);
      previous[j] = e;
      for (int c = 0; c < 3; ++c) value(e[c] / kDegToRad);
    }
    out += '\n';
  }
  return out;
}

}  // namespace

Result<Character> read_bvh(const std::string& path, const LoadOptions& options) {
  return guarded_result(path, [&]() -> Result<Character> {
    const FileBuffer file(path, options.limits.max_file_bytes);
    return BvhParser(path, file.bytes(), options.limits).parse();
  });
}

Result<Character> read_bvh_bytes(std::string_view bytes, const std::string& name, const LoadOptions& options) {
  return guarded_result(name, [&]() -> Result<Character> {
    if (bytes.size() > options.limits.max_file_bytes)
      fail_limit(name, "the file size in bytes", bytes.size(), options.limits.max_file_bytes, "max_file_bytes");
    return BvhParser(name, bytes, options.limits).parse();
  });
}

Status write_bvh(const Skeleton& skeleton, const DenseClip& dense, const std::string& out_path,
                 const BvhWriteOptions& options) {
  return guarded_result(out_path, [&]() -> Status {
    return write_file_atomically(out_path, write_bvh_text(skeleton, dense, out_path, options));
  });
}

}  // namespace chainshift::io
