#include "io/joints_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "common/error.h"
#include "io/file.h"
#include "io/json_util.h"

namespace glove {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One content line of a file: its 1-based line number and its entries.
struct Row {
  int line = 0;
  std::vector<std::string_view> tokens;
};

std::string display(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string where(int line) { return "line " + std::to_string(line); }
std::string where(int line, int frame) {
  return "line " + std::to_string(line) + " (frame " + std::to_string(frame) + ")";
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Entries are separated by whitespace and/or single commas; an empty entry (",," or a comma at
// the start or end of the line) is an error.
std::vector<std::string_view> split_line(std::string_view s, const std::string& what, int line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  bool comma_pending = true;  // a comma before the first entry counts as an empty entry
  bool after_comma = false;
  while (i < s.size()) {
    const char c = s[i];
    if (is_space(c)) {
      ++i;
    } else if (c == ',') {
      if (comma_pending)
        throw Error(what, where(line) + ": empty entry (a comma with nothing before it)");
      comma_pending = true;
      after_comma = true;
      ++i;
    } else {
      size_t j = i;
      while (j < s.size() && !is_space(s[j]) && s[j] != ',') ++j;
      out.push_back(s.substr(i, j - i));
      comma_pending = false;
      after_comma = false;
      i = j;
    }
  }
  if (after_comma)
    throw Error(what, where(line) + ": empty entry (a comma at the end of the line)");
  return out;
}

// Non-blank lines that are not '#' comments.
std::vector<Row> content_rows(const std::string& text, const std::string& what) {
  std::vector<Row> rows;
  size_t pos = text.starts_with("\xEF\xBB\xBF") ? 3 : 0;  // a UTF-8 byte order mark (Excel)
  int line = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string_view s(text.data() + pos, end - pos);
    pos = end + 1;
    ++line;
    size_t first = 0;
    while (first < s.size() && is_space(s[first])) ++first;
    if (first == s.size() || s[first] == '#') continue;
    if (s.find('\0') != std::string_view::npos)
      throw Error(what, where(line) + ": contains a NUL byte (not a text file?)");
    rows.push_back({line, split_line(s, what, line)});
  }
  return rows;
}

enum class Parsed { kNumber, kNotNumber, kOutOfRange };

// Whole-token std::from_chars; a leading '+' is allowed. NaN and inf parse as numbers.
Parsed parse_number(std::string_view tok, double& x) {
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-' && tok[1] != '+') tok.remove_prefix(1);
  const char* end = tok.data() + tok.size();
  const auto res = std::from_chars(tok.data(), end, x);
  if (res.ec == std::errc::result_out_of_range && res.ptr == end) return Parsed::kOutOfRange;
  if (res.ec != std::errc() || res.ptr != end) return Parsed::kNotNumber;
  return Parsed::kNumber;
}

bool is_number(std::string_view tok) {
  double x;
  return parse_number(tok, x) != Parsed::kNotNumber;
}

// The numbers of a data row after `skip` leading entries. Non-numbers, out-of-range values and
// infinities are errors; NaN is returned as NaN (the caller decides).
std::vector<double> row_numbers(const Row& row, int skip, int frame, const std::string& what) {
  std::vector<double> v;
  v.reserve(row.tokens.size());
  for (size_t i = skip; i < row.tokens.size(); ++i) {
    const std::string_view tok = row.tokens[i];
    const std::string entry = "entry " + std::to_string(i + 1) + " '" + std::string(tok) + "'";
    double x = 0;
    switch (parse_number(tok, x)) {
      case Parsed::kNotNumber:
        throw Error(what, where(row.line, frame) + ": " + entry + " is not a number");
      case Parsed::kOutOfRange:
        throw Error(what, where(row.line, frame) + ": " + entry + " is out of double range");
      case Parsed::kNumber:
        break;
    }
    if (std::isinf(x)) throw Error(what, where(row.line, frame) + ": " + entry + " is infinite");
    v.push_back(x);
  }
  return v;
}

// A marker error over a joint kilometres away is no figure (a pose's translation has the same
// bound); such a value is a unit or a column mistake.
void check_joint_distance(const Eigen::Vector3d& p, int index, const std::string& name, int line,
                          int frame, const std::string& what) {
  const double far = p.cwiseAbs().maxCoeff();
  if (far > kMaxJointCoordinateM)
    throw Error(what, where(line, frame) + ": joint " + std::to_string(index) + " (" + name +
                          ") lies " + display(far) +
                          " m from the camera along an axis, more than "
                          "the " +
                          display(kMaxJointCoordinateM) + " m a hand can be (wrong unit?)");
  // Camera frame, z along the optical axis: a joint at or behind the camera is a flipped axis
  // or another frame, and its marker error would be a figure of nothing.
  if (!(p.z() >= kMinJointDepthM))
    throw Error(what, where(line, frame) + ": joint " + std::to_string(index) + " (" + name +
                          ") lies at z = " + display(p.z()) +
                          " m, not in front of the camera (at least " + display(kMinJointDepthM) +
                          " m; the file must be in the camera frame, z along the optical axis)");
}

std::string labels_of(const Row& row, int skip) {
  std::string s;
  for (int i = 0; i < skip; ++i) {
    if (i) s += ' ';
    s += row.tokens[i];
  }
  return s;
}

void check_skip(int skip, const std::string& what) {
  if (skip < 0) throw Error(what, "skip_columns must be >= 0, got " + std::to_string(skip));
}

// The kept joints: `joints` (checked against T, no repeats) or all T.
std::vector<int> selection(const std::vector<int>& joints, int T, const std::string& what) {
  if (joints.empty()) {
    std::vector<int> all(T);
    for (int t = 0; t < T; ++t) all[t] = t;
    return all;
  }
  std::vector<bool> seen(T, false);
  for (int j : joints) {
    if (j < 0 || j >= T)
      throw Error(what, "joint index " + std::to_string(j) + " is out of range [0, " +
                            std::to_string(T - 1) + "] (the file has " + std::to_string(T) +
                            " joints)");
    if (seen[j]) throw Error(what, "joint index " + std::to_string(j) + " is selected twice");
    seen[j] = true;
  }
  return joints;
}

// Lower-case suffix of a 3T header's column name: "x", "y", "z" after an optional '_' or '.'.
std::optional<std::string> strip_axis(std::string_view col, char axis) {
  if (col.size() < 2) return std::nullopt;
  if (std::tolower(static_cast<unsigned char>(col.back())) != axis) return std::nullopt;
  col.remove_suffix(1);
  if (col.back() == '_' || col.back() == '.') col.remove_suffix(1);
  if (col.empty()) return std::nullopt;
  return std::string(col);
}

// Names from a header of T names or 3T column names.
std::vector<std::string> header_names(const Row& header, int skip, int T, const std::string& what) {
  const int n = static_cast<int>(header.tokens.size()) - skip;
  // The names go into metrics.json and the report: JSON holds UTF-8 only.
  for (const auto& token : header.tokens)
    if (!json_util::valid_utf8(std::string(token)))
      throw Error(what, where(header.line) + ": a header name is not valid UTF-8 text");
  std::vector<std::string> names;
  // metrics.json keys the per-marker errors by name: a name twice would keep one of the two.
  auto check_unique = [&] {
    for (size_t a = 0; a < names.size(); ++a)
      for (size_t b = 0; b < a; ++b)
        if (names[a] == names[b])
          throw Error(what, where(header.line) + ": header names joints " + std::to_string(b) +
                                " and " + std::to_string(a) + " both '" + names[a] + "'");
  };
  if (n == T) {
    for (int t = 0; t < T; ++t) names.emplace_back(header.tokens[skip + t]);
    check_unique();
    return names;
  }
  if (n == 3 * T) {
    for (int t = 0; t < T; ++t) {
      std::optional<std::string> base[3];
      for (int a = 0; a < 3; ++a) base[a] = strip_axis(header.tokens[skip + 3 * t + a], "xyz"[a]);
      if (!base[0] || !base[1] || !base[2] || *base[0] != *base[1] || *base[0] != *base[2])
        throw Error(what, where(header.line) + ": header columns " + std::to_string(3 * t + 1) +
                              "-" + std::to_string(3 * t + 3) + " '" +
                              std::string(header.tokens[skip + 3 * t]) + " " +
                              std::string(header.tokens[skip + 3 * t + 1]) + " " +
                              std::string(header.tokens[skip + 3 * t + 2]) +
                              "' are not <name>_x <name>_y <name>_z");
      names.push_back(*base[0]);
    }
    check_unique();
    return names;
  }
  throw Error(what, where(header.line) + ": header has " + std::to_string(n) +
                        " names but the frames have " + std::to_string(T) + " joints (" +
                        std::to_string(3 * T) + " numbers); give " + std::to_string(T) +
                        " names or " + std::to_string(3 * T) + " column names");
}

// Splits rows into an optional header (first row whose first non-skipped entry is not a number)
// and data rows; checks that there is data and that every row has the skipped columns.
struct Table {
  std::optional<Row> header;
  std::vector<Row> data;
};
Table split_table(std::vector<Row> rows, int skip, const std::string& what) {
  Table t;
  for (size_t i = 0; i < rows.size(); ++i) {
    Row& r = rows[i];
    if (static_cast<int>(r.tokens.size()) <= skip)
      throw Error(what, where(r.line) + ": has " + std::to_string(r.tokens.size()) +
                            " entries, but " + std::to_string(skip) +
                            " leading columns are skipped and numbers must follow");
    if (i == 0 && !is_number(r.tokens[skip])) {
      t.header = std::move(r);
      continue;
    }
    t.data.push_back(std::move(r));
  }
  if (t.data.empty())
    throw Error(what, t.header ? "has a header line but no frames"
                               : "no frames (the file is empty or holds only comments)");
  return t;
}

// The camera u, v, d are converted with: its size does not enter (render/camera.h's
// check_intrinsics asks for one).
void check_uvd_camera(const Intrinsics& K, const std::string& what) {
  const auto ok = [](double x) { return std::isfinite(x) && x > 0; };
  if (!ok(K.fx) || !ok(K.fy) || !std::isfinite(K.cx) || !std::isfinite(K.cy) || !ok(K.depth_unit))
    throw Error(what,
                "invalid intrinsics (fx, fy and depth_unit must be positive, cx and cy "
                "finite): fx = " +
                    display(K.fx) + ", fy = " + display(K.fy) + ", cx = " + display(K.cx) +
                    ", cy = " + display(K.cy) + ", depth_unit = " + display(K.depth_unit));
}

}  // namespace

MarkerTrack parse_joints_text(const std::string& text, const std::string& what,
                              const JointsTextOptions& options) {
  if (!std::isfinite(options.unit) || options.unit <= 0)
    throw Error(what, "unit must be a positive number of metres per file unit, got " +
                          display(options.unit));
  check_skip(options.skip_columns, what);
  const int skip = options.skip_columns;
  const Table table = split_table(content_rows(text, what), skip, what);

  // T from the first frame.
  const Row& first = table.data.front();
  const int n0 = static_cast<int>(first.tokens.size()) - skip;
  if (n0 % 3 != 0)
    throw Error(what, where(first.line, 1) + ": has " + std::to_string(n0) +
                          " numbers, not a multiple of 3 (x y z per joint)");
  const int T = n0 / 3;
  std::vector<std::string> all_names;
  if (table.header) {
    // A header that fits the second frame but not the first: the first frame is the odd one
    // (a joint missing from its line), not the header.
    const int names_given = static_cast<int>(table.header->tokens.size()) - skip;
    if (names_given != T && names_given != 3 * T && table.data.size() > 1) {
      const int n1 = static_cast<int>(table.data[1].tokens.size()) - skip;
      if (n1 == 3 * names_given || n1 == names_given)
        throw Error(what, where(first.line, 1) + ": has " + std::to_string(n0) + " numbers (" +
                              std::to_string(T) + " joints) but the header (" +
                              where(table.header->line) + ") and frame 2 (" +
                              where(table.data[1].line) + ") have " + std::to_string(n1 / 3) +
                              " joints; every frame must have the same joints");
    }
    all_names = header_names(*table.header, skip, T, what);
  } else {
    for (int t = 0; t < T; ++t) all_names.push_back("joint_" + std::to_string(t));
  }
  const std::vector<int> keep = selection(options.joints, T, what);

  MarkerTrack track;
  track.source = what;
  for (int j : keep) track.names.push_back(all_names[j]);
  const double y_sign = options.y_up ? -1.0 : 1.0;
  for (size_t f = 0; f < table.data.size(); ++f) {
    const Row& row = table.data[f];
    const int frame = static_cast<int>(f) + 1;
    const std::vector<double> v = row_numbers(row, skip, frame, what);
    const int n = static_cast<int>(v.size());
    if (n != 3 * T) {
      const std::string t_text =
          n % 3 == 0 ? " (" + std::to_string(n / 3) + " joints)" : " (not a multiple of 3)";
      throw Error(what, where(row.line, frame) + ": has " + std::to_string(n) + " numbers" +
                            t_text + " but frame 1 (" + where(first.line) + ") has " +
                            std::to_string(3 * T) + " (" + std::to_string(T) +
                            " joints); every frame must have the same joints");
    }
    Eigen::Matrix3Xd P(3, keep.size());
    for (int t = 0; t < T; ++t) {
      const double* p = &v[3 * t];
      const int nans = std::isnan(p[0]) + std::isnan(p[1]) + std::isnan(p[2]);
      if (nans > 0 && !(options.nan_is_invisible && nans == 3))
        throw Error(what, where(row.line, frame) + ": joint " + std::to_string(t) + " (" +
                              all_names[t] + ") has NaN " +
                              (options.nan_is_invisible
                                   ? "in some but not all of x y z"
                                   : "(set nan_is_invisible to read 'nan nan nan' as a "
                                     "joint that is not visible)"));
    }
    for (size_t k = 0; k < keep.size(); ++k) {
      const double* p = &v[3 * keep[k]];
      if (std::isnan(p[0])) {
        P.col(k).setConstant(kNaN);
        continue;
      }
      P.col(k) = Eigen::Vector3d(p[0], y_sign * p[1], p[2]) * options.unit;
      if (!P.col(k).allFinite())
        throw Error(what, where(row.line, frame) + ": joint " + std::to_string(keep[k]) +
                              " is too large to convert to metres");
      check_joint_distance(P.col(k), keep[k], all_names[keep[k]], row.line, frame, what);
    }
    track.positions.push_back(std::move(P));
    track.lines.push_back(row.line);
    track.labels.push_back(labels_of(row, skip));
  }
  return track;
}

MarkerTrack load_joints_text(const std::string& path, const JointsTextOptions& options) {
  return parse_joints_text(read_file(path), path, options);
}

const std::array<std::string_view, kNyuJointCount>& nyu_joint_names() {
  static const std::array<std::string_view, kNyuJointCount> names = {
      "F1_KNU3_A", "F1_KNU3_B", "F1_KNU2_A", "F1_KNU2_B", "F1_KNU1_A", "F1_KNU1_B",
      "F2_KNU3_A", "F2_KNU3_B", "F2_KNU2_A", "F2_KNU2_B", "F2_KNU1_A", "F2_KNU1_B",
      "F3_KNU3_A", "F3_KNU3_B", "F3_KNU2_A", "F3_KNU2_B", "F3_KNU1_A", "F3_KNU1_B",
      "F4_KNU3_A", "F4_KNU3_B", "F4_KNU2_A", "F4_KNU2_B", "F4_KNU1_A", "F4_KNU1_B",
      "TH_KNU3_A", "TH_KNU3_B", "TH_KNU2_A", "TH_KNU2_B", "TH_KNU1_A", "TH_KNU1_B",
      "PALM_1",    "PALM_2",    "PALM_3",    "PALM_4",    "PALM_5",    "PALM_6"};
  return names;
}

std::vector<int> nyu_eval_joints_14() {
  return {0, 3, 6, 9, 12, 15, 18, 21, 24, 25, 27, 30, 31, 32};
}

Intrinsics nyu_kinect_intrinsics() {
  Intrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = 588.036865;
  K.fy = 587.075073;
  K.cx = 320.0;
  K.cy = 240.0;
  K.depth_unit = 0.001;
  return K;
}

namespace {

// cameras: one for every line, or (shared) one for all.
MarkerTrack parse_uvd(const std::string& text, const std::string& what,
                      std::span<const Intrinsics> cameras, bool shared,
                      const NyuUvdOptions& options) {
  for (const Intrinsics& K : cameras) check_uvd_camera(K, what);
  check_skip(options.skip_columns, what);
  const int skip = options.skip_columns;
  const std::vector<int> keep = selection(options.joints, kNyuJointCount, what);
  const Table table = split_table(content_rows(text, what), skip, what);
  constexpr int kNumbers = 3 * kNyuJointCount;
  if (!shared && table.data.size() != cameras.size())
    throw Error(what, std::to_string(table.data.size()) + " frames of joints but " +
                          std::to_string(cameras.size()) + " cameras (one per depth frame)");

  MarkerTrack track;
  track.source = what;
  for (int j : keep) track.names.emplace_back(nyu_joint_names()[j]);
  for (size_t f = 0; f < table.data.size(); ++f) {
    const Row& row = table.data[f];
    const int frame = static_cast<int>(f) + 1;
    const Intrinsics& K = cameras[shared ? 0 : f];
    const std::vector<double> v = row_numbers(row, skip, frame, what);
    if (static_cast<int>(v.size()) != kNumbers)
      throw Error(what, where(row.line, frame) + ": has " + std::to_string(v.size()) +
                            " numbers, expected " + std::to_string(kNumbers) +
                            " (u v d for each of the " + std::to_string(kNyuJointCount) +
                            " NYU joints)" +
                            (skip ? " after " + std::to_string(skip) + " skipped columns" : ""));
    for (int t = 0; t < kNyuJointCount; ++t) {
      const double* p = &v[3 * t];
      const int nans = std::isnan(p[0]) + std::isnan(p[1]) + std::isnan(p[2]);
      if (nans > 0 && !(options.nan_is_invisible && nans == 3))
        throw Error(what, where(row.line, frame) + ": joint " + std::to_string(t) + " (" +
                              std::string(nyu_joint_names()[t]) + ") has NaN " +
                              (options.nan_is_invisible
                                   ? "in some but not all of u v d"
                                   : "(set nan_is_invisible to read 'nan nan nan' as a "
                                     "joint that is not visible)"));
    }
    Eigen::Matrix3Xd P(3, keep.size());
    for (size_t k = 0; k < keep.size(); ++k) {
      const int t = keep[k];
      const double u = v[3 * t], vv = v[3 * t + 1], d = v[3 * t + 2];
      if (std::isnan(d) || d == 0) {  // no depth: not visible
        P.col(k).setConstant(kNaN);
        continue;
      }
      if (d < 0)
        throw Error(what, where(row.line, frame) + ": joint " + std::to_string(t) + " (" +
                              std::string(nyu_joint_names()[t]) + ") has negative depth d = " +
                              display(d) + " (0 means no depth; a 3D point needs d > 0)");
      // A joint may lie off the image (a hand at its edge), but not by more than the image's
      // own size: such a u or v is another camera's or a column mistake.
      if (!(u >= -K.width && u <= 2.0 * K.width && vv >= -K.height && vv <= 2.0 * K.height))
        throw Error(what, where(row.line, frame) + ": joint " + std::to_string(t) + " (" +
                              std::string(nyu_joint_names()[t]) + ") is at (u, v) = (" +
                              display(u) + ", " + display(vv) + ") px, more than the image's " +
                              std::to_string(K.width) + " x " + std::to_string(K.height) +
                              " px off it (wrong intrinsics or columns?)");
      P.col(k) = K.unproject(u, vv, d * K.depth_unit);
      if (!P.col(k).allFinite())
        throw Error(what, where(row.line, frame) + ": joint " + std::to_string(t) +
                              " is too large to convert to metres");
      check_joint_distance(P.col(k), t, std::string(nyu_joint_names()[t]), row.line, frame, what);
    }
    track.positions.push_back(std::move(P));
    track.lines.push_back(row.line);
    track.labels.push_back(labels_of(row, skip));
  }
  return track;
}

}  // namespace

MarkerTrack parse_nyu_uvd_csv(const std::string& text, const std::string& what, const Intrinsics& K,
                              const NyuUvdOptions& options) {
  return parse_uvd(text, what, std::span<const Intrinsics>(&K, 1), true, options);
}

MarkerTrack load_nyu_uvd_csv(const std::string& path, const Intrinsics& K,
                             const NyuUvdOptions& options) {
  return parse_nyu_uvd_csv(read_file(path), path, K, options);
}

MarkerTrack parse_nyu_uvd_csv(const std::string& text, const std::string& what,
                              std::span<const Intrinsics> cameras, const NyuUvdOptions& options) {
  return parse_uvd(text, what, cameras, false, options);
}

MarkerTrack load_nyu_uvd_csv(const std::string& path, std::span<const Intrinsics> cameras,
                             const NyuUvdOptions& options) {
  return parse_uvd(read_file(path), path, cameras, false, options);
}

}  // namespace glove
