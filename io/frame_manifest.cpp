#include "io/frame_manifest.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <new>
#include <set>
#include <string_view>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "common/error.h"
#include "io/depth_io.h"
#include "io/file.h"
#include "io/intrinsics_io.h"
#include "io/json_util.h"
#include "io/pose_io.h"

namespace glove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Paths in a manifest are relative to its folder, so a data folder can be moved as a whole.
std::string resolve(const fs::path& base, const std::string& p) {
  const fs::path q(p);
  return q.is_absolute() ? q.string() : (base / q).string();
}

// Adds "(frame 2 of manifest.json)" to an error about a frame's file, keeping the file as the
// subject, so the user learns both which file is bad and which entry named it.
[[noreturn]] void rethrow_with_context(const Error& e, const std::string& where,
                                       const std::string& source) {
  throw Error(e.subject(), e.problem() + " (" + where + " of " + source + ")");
}

struct FrameSpec {
  std::string name, where;  // where: "frame 2 (frames[1])", for messages
  Intrinsics camera;
  DepthFormat format = DepthFormat::kPng16;
  std::string depth_path, mask_path, pose_path, intrinsics_path;
  std::optional<Pose> inline_pose;
};

// A wrong depth_unit (1 for millimetre data: the hand at 400 m) would fail much later as "no hand
// pixels", or fit a hand metres away.
void check_hand_distance(const LoadedFrame& f, const FrameSpec& s, const std::string& source) {
  const std::optional<double> at = hand_distance_m(f.depth, f.mask ? &*f.mask : nullptr);
  if (!at || (*at >= kNearestHandM && *at <= kFarthestHandM)) return;
  // The units depth files are stored in (metres, centimetres, millimetres, 0.1 mm): the advice
  // names the one that puts this hand nearest 0.5 m. The depths alone cannot tell a wrong unit
  // from depths that are not a hand's (or a mask on something else), so it says both.
  const double stored = *at / s.camera.depth_unit;  // the hand's depth in stored units
  double best = 0, best_at = 0;
  const char* best_name = "";
  for (const auto& [unit, name] : {std::pair{1.0, "metres"}, std::pair{0.01, "centimetres"},
                                   std::pair{0.001, "millimetres"}, std::pair{0.0001, "0.1 mm"}}) {
    const double z = stored * unit;
    if (z < kNearestHandM || z > kFarthestHandM || unit == s.camera.depth_unit) continue;
    if (best == 0 || std::abs(std::log(z / 0.5)) < std::abs(std::log(best_at / 0.5)))
      best = unit, best_at = z, best_name = name;
  }
  char advice[240];
  if (best > 0)
    std::snprintf(advice, sizeof advice,
                  "check depth_unit in the intrinsics (with %g, %s, the hand would lie at %.3g m); "
                  "if it is right, these depths or this mask are not a hand's",
                  best, best_name, best_at);
  else
    std::snprintf(advice, sizeof advice,
                  "no common depth_unit (1, 0.01, 0.001, 0.0001 m) puts it within that range: "
                  "these depths or this mask are not a hand's");
  char msg[600];
  std::snprintf(msg, sizeof msg,
                "the hand would lie %.4g m from the camera (%s, with depth_unit %g m per stored "
                "unit), where no depth camera sees a hand (%.2g to %.0f m) and no command reads "
                "one; %s",
                *at, f.mask ? "median of the mask's depths" : "nearest percent of the depths",
                s.camera.depth_unit, kNearestHandM, kFarthestHandM, advice);
  throw Error(s.depth_path, std::string(msg) + " (" + s.where + " of " + source + ")");
}

// The same depth file twice (two entries, or a link in a folder) would weigh that frame double
// without a word. Files are identified as fs::equivalent does (device and inode), one lookup
// per frame.
class DepthFiles {
 public:
  void check(const FrameSpec& s, const std::string& source) {
    struct stat st {};
    if (::stat(s.depth_path.c_str(), &st) != 0) return;
    const auto [it, fresh] = seen_.emplace(std::pair(st.st_dev, st.st_ino), s.name);
    if (!fresh)
      throw Error(source,
                  s.where + ": its depth file " + s.depth_path + " is also " + it->second + "'s");
  }

 private:
  std::map<std::pair<dev_t, ino_t>, std::string> seen_;  // (device, inode) -> frame name
};

// A copied frame (a folder copied twice, one file saved under two names) is another file, so
// DepthFiles does not see it, and it weighs twice in the fit. A sensor never repeats a frame
// pixel for pixel; a renderer may, so it is a notice, not an error.
void note_identical_frames(FrameSet& set) {
  std::unordered_map<size_t, size_t> first_with_hash;
  for (size_t i = 0; i < set.frames.size(); ++i) {
    const std::vector<float>& d = set.frames[i].depth.depth;
    const size_t h = std::hash<std::string_view>{}(
        std::string_view(reinterpret_cast<const char*>(d.data()), d.size() * sizeof(float)));
    const auto [it, added] = first_with_hash.emplace(h, i);
    if (added) continue;
    const LoadedFrame& a = set.frames[it->second];
    const LoadedFrame& b = set.frames[i];
    if (a.depth.width == b.depth.width && a.depth.height == b.depth.height &&
        a.depth.depth == b.depth.depth)
      set.notices.push_back(b.name + "'s depth image is " + a.name +
                            "'s, pixel for pixel: a copied frame? It counts twice in a fit");
  }
}

LoadedFrame load_frame(const FrameSpec& s, const std::string& source) {
  LoadedFrame f;
  f.name = s.name;
  f.camera = s.camera;
  f.depth_path = s.depth_path;
  f.mask_path = s.mask_path;
  f.pose_path = s.pose_path;
  f.intrinsics_path = s.intrinsics_path;
  try {
    f.depth = s.format == DepthFormat::kNyu ? read_depth_nyu_png(s.depth_path, s.camera)
                                            : read_depth_png(s.depth_path, s.camera);
    if (!s.mask_path.empty()) f.mask = read_mask_png(s.mask_path, s.camera.width, s.camera.height);
    if (!s.pose_path.empty()) f.initial_pose = read_pose_json(s.pose_path);
  } catch (const Error& e) {
    rethrow_with_context(e, s.where, source);
  }
  if (s.inline_pose) f.initial_pose = s.inline_pose;

  const auto has_depth = [](float z) { return z > 0; };
  if (std::none_of(f.depth.depth.begin(), f.depth.depth.end(), has_depth))
    throw Error(s.depth_path, "empty frame: no pixel has a depth measurement (all are 0) (" +
                                  s.where + " of " + source + ")");
  if (f.mask) {
    long hand = 0, measured = 0;
    for (size_t i = 0; i < f.mask->label.size(); ++i) {
      if (!f.mask->label[i]) continue;
      ++hand;
      measured += has_depth(f.depth.depth[i]);
    }
    if (hand == 0)
      throw Error(s.mask_path, "empty mask: no hand pixels (" + s.where + " of " + source + ")");
    if (measured == 0)
      throw Error(s.mask_path, "none of the mask's " + std::to_string(hand) +
                                   " hand pixels has a depth measurement in " + s.depth_path +
                                   " (" + s.where + " of " + source + ")");
  }
  check_hand_distance(f, s, source);
  return f;
}

// An "intrinsics" value: a path (relative to base) or an inline object.
Intrinsics intrinsics_value(const json& v, const fs::path& base, const std::string& manifest,
                            const std::string& field, std::string& file_out) {
  file_out.clear();
  if (v.is_string()) {
    const std::string file = resolve(base, v.get<std::string>());
    file_out = file;
    try {
      return read_intrinsics_json(file);
    } catch (const Error& e) {
      // Say where the path came from: the file alone does not tell which manifest named it.
      throw Error(file, e.problem() + " (" + field + " of " + manifest + ")");
    }
  }
  if (v.is_object()) {
    try {
      return parse_intrinsics_json(v.dump(), manifest);
    } catch (const Error& e) {
      throw Error(manifest, field + ": " + e.problem());
    }
  }
  throw Error(manifest, field + " must be a path or an intrinsics object, got " + v.type_name());
}

std::string string_field(const json& entry, const char* key, const std::string& manifest,
                         const std::string& where) {
  const json& v = entry.at(key);
  if (!v.is_string() || v.get<std::string>().empty())
    throw Error(manifest,
                where + ": field '" + key + "' must be a non-empty path string, got " + v.dump());
  // JSON allows \u0000 in a string; a C path would silently end there.
  if (v.get<std::string>().find('\0') != std::string::npos)
    throw Error(manifest, where + ": field '" + key + "' contains a NUL character");
  return v.get<std::string>();
}

// A file in `folder` whose name is `name` but for letter case ("Mask.png" for "mask.png"), or
// "" if none. Names are case-sensitive here; on a drive from a case-insensitive system a file
// that looks right would be passed over without a word.
std::string case_variant(const fs::path& folder, const std::string& name) {
  const auto lower = [](std::string t) {
    for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return t;
  };
  const std::string want = lower(name);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    std::string n = entry.path().filename().string();
    if (n != name && lower(n) == want) return n;
  }
  return {};
}

// " (there is Depth.png: file names are case-sensitive, ...)" when `file` has a case variant.
std::string case_hint(const fs::path& file) {
  const std::string v = case_variant(file.parent_path(), file.filename().string());
  return v.empty() ? std::string()
                   : " (there is " + v + ": file names are case-sensitive, this one must be " +
                         file.filename().string() + ")";
}

// Every frame is held at full resolution until the work: a set larger than the machine's memory
// fails on the frame that crosses it, named with what was held before it.
LoadedFrame load_frame_held(const FrameSpec& s, const std::string& source, const FrameSet& held) {
  try {
    return load_frame(s, source);
  } catch (const std::bad_alloc&) {
    size_t bytes = 0;
    for (const LoadedFrame& f : held.frames)
      bytes += f.depth.depth.size() * sizeof(float) + (f.mask ? f.mask->label.size() : 0);
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "out of memory reading it, with %zu frames (%.0f MB) held before it: more or "
                  "larger frames than this machine holds",
                  held.frames.size(), bytes / 1e6);
    throw Error(s.depth_path, std::string(msg) + " (" + s.where + " of " + source + ")");
  }
}

}  // namespace

FrameSet load_frame_manifest(const std::string& path) {
  const std::string text = read_file(path);
  // An image given for the frames: say so rather than print its bytes as a JSON error.
  if (text.starts_with("\x89PNG\r\n\x1a\n"))
    throw Error(path,
                "is a PNG image, not a frame manifest: give the frames' folder (with "
                "intrinsics.json and N/depth.png) or a manifest JSON (docs/io.md)");
  const json j = json_util::parse(text, path);
  // The results of `glove track` (poses.json) are a list: the likeliest file passed by mistake.
  if (j.is_array())
    throw Error(path,
                "is a JSON list, not a frame manifest (an object with \"intrinsics\" and "
                "\"frames\", docs/io.md); `glove track` writes its poses.json as such a list, "
                "`glove init` writes a manifest");
  json_util::require_object(j, path, "");
  // The camera file beside the frames, passed in their place.
  if (!j.contains("frames") && j.contains("fx") && j.contains("width"))
    throw Error(path,
                "is an intrinsics file, not a frame manifest: give the folder it is in (with "
                "N/depth.png beside it) or a manifest JSON (docs/io.md)");
  const std::set<std::string> known_top(kManifestFields.begin(), kManifestFields.end());
  for (const auto& [key, value] : j.items())
    if (!known_top.count(key))
      throw Error(path, "unknown field '" + key +
                            "' (known: " + json_util::field_list(kManifestFields) + ")");
  const fs::path base = fs::path(path).parent_path();

  DepthFormat format = DepthFormat::kPng16;
  if (j.contains("depth_format")) {
    const json& f = j.at("depth_format");
    if (f == "png16") {
      format = DepthFormat::kPng16;
    } else if (f == "nyu") {
      format = DepthFormat::kNyu;
    } else {
      throw Error(path, "field 'depth_format' must be \"png16\" or \"nyu\", got " + f.dump());
    }
  }
  std::optional<Intrinsics> shared_camera;
  std::string shared_camera_path;
  if (j.contains("intrinsics"))
    shared_camera =
        intrinsics_value(j.at("intrinsics"), base, path, "field 'intrinsics'", shared_camera_path);

  if (!j.contains("frames"))
    throw Error(path, "missing field 'frames' (an array of {\"depth\": \"...\"} entries)");
  const json& frames = j.at("frames");
  if (!frames.is_array())
    throw Error(path, std::string("field 'frames' must be an array, got ") + frames.type_name());
  if (frames.empty()) throw Error(path, "no frames: field 'frames' is empty");

  FrameSet set;
  set.source = path;
  set.depth_format = format;
  const std::set<std::string> known_frame(kManifestFrameFields.begin(), kManifestFrameFields.end());
  DepthFiles depth_files;
  std::set<std::string> names;
  for (size_t i = 0; i < frames.size(); ++i) {
    const json& e = frames[i];
    FrameSpec s;
    s.name = "frame " + std::to_string(i + 1);
    s.where = s.name + " (frames[" + std::to_string(i) + "])";
    if (!e.is_object())
      throw Error(path, s.where + " must be an object, got " + std::string(e.type_name()));
    for (const auto& [key, value] : e.items())
      if (!known_frame.count(key))
        throw Error(path, s.where + ": unknown field '" + key +
                              "' (known: " + json_util::field_list(kManifestFrameFields) + ")");
    if (e.contains("name")) {
      if (!e.at("name").is_string()) throw Error(path, s.where + ": field 'name' must be a string");
      s.name = e.at("name").get<std::string>();
      // Names head progress lines, tables and the report: one line of printable text.
      // (JSON strings are UTF-8: besides ASCII's controls, the C1 controls U+0080-U+009F, NEL
      // among them, are C2 80-9F, and the line and paragraph separators U+2028/9 E2 80 A8/A9.)
      const std::string& n = s.name;
      const auto b = [&](size_t k) { return static_cast<unsigned char>(n[k]); };
      bool control = false;
      for (size_t i = 0; i < n.size() && !control; ++i) {
        control = b(i) < 0x20 || b(i) == 0x7f ||
                  (b(i) == 0xc2 && i + 1 < n.size() && b(i + 1) >= 0x80 && b(i + 1) <= 0x9f) ||
                  (b(i) == 0xe2 && i + 2 < n.size() && b(i + 1) == 0x80 &&
                   (b(i + 2) == 0xa8 || b(i + 2) == 0xa9));
      }
      if (n.empty() || n.size() > 200 || control)
        throw Error(path, s.where +
                              ": field 'name' must be 1 to 200 characters of one line of text, "
                              "without control characters");
    }
    if (!e.contains("depth")) throw Error(path, s.where + ": missing field 'depth' (a depth PNG)");
    s.depth_path = resolve(base, string_field(e, "depth", path, s.where));
    if (e.contains("mask")) s.mask_path = resolve(base, string_field(e, "mask", path, s.where));
    if (e.contains("intrinsics")) {
      s.camera = intrinsics_value(e.at("intrinsics"), base, path, s.where + ": field 'intrinsics'",
                                  s.intrinsics_path);
    } else if (shared_camera) {
      s.camera = *shared_camera;
      s.intrinsics_path = shared_camera_path;
    } else {
      throw Error(path, s.where +
                            ": no intrinsics (give \"intrinsics\" at the top level or in "
                            "the frame)");
    }
    if (e.contains("pose")) {
      const json& p = e.at("pose");
      if (p.is_string()) {
        s.pose_path = resolve(base, string_field(e, "pose", path, s.where));
      } else if (p.is_object()) {
        try {
          s.inline_pose = parse_pose_json(p.dump(), path);
        } catch (const Error& err) {
          throw Error(path, s.where + ": field 'pose': " + err.problem());
        }
      } else {
        throw Error(path, s.where + ": field 'pose' must be a path or a pose object, got " +
                              std::string(p.type_name()));
      }
    }
    s.format = format;
    // Messages and metrics name frames by their names, so two frames must not share one.
    if (!names.insert(s.name).second)
      throw Error(path, s.where + ": the name \"" + s.name + "\" is another frame's too");
    depth_files.check(s, path);
    set.frames.push_back(load_frame_held(s, path, set));
  }
  note_identical_frames(set);
  return set;
}

// A link there that leads nowhere (dangling, or a loop) is not a missing file: said as such.
void require_reachable(const std::string& path) {
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(path, ec)) && !fs::exists(path, ec))
    throw Error(path, "is there but cannot be reached (a broken link?)");
}

FrameSet load_frame_folder(const std::string& dir) {
  DepthFiles depth_files;
  const fs::path root(dir);
  const std::string intrinsics_path = (root / "intrinsics.json").string();
  std::error_code ec;
  require_reachable(intrinsics_path);
  if (!fs::exists(intrinsics_path, ec))
    throw Error(intrinsics_path,
                "missing: a frame folder needs intrinsics.json beside its "
                "numbered frame folders 1/, 2/, ..." +
                    case_hint(intrinsics_path));
  const Intrinsics camera = read_intrinsics_json(intrinsics_path);

  std::vector<std::pair<unsigned long long, fs::path>> numbered;
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    const std::string n = entry.path().filename().string();
    if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos) continue;
    // A numbered entry is a frame: one that is no folder (a file, a link to nothing or a loop of
    // links) would drop that frame without a word.
    std::error_code entry_ec;
    if (!entry.is_directory(entry_ec))
      throw Error(entry.path().string(),
                  entry_ec ? "a numbered entry that cannot be followed (" + entry_ec.message() +
                                 "); numbered entries are frame folders"
                           : std::string("is numbered like a frame folder but is not a folder"));
    if (n.size() > 9) throw Error(entry.path().string(), "a frame number of more than 9 digits");
    numbered.emplace_back(std::stoull(n), entry.path());
  }
  if (ec) throw Error(dir, "cannot list the folder: " + ec.message());
  std::sort(numbered.begin(), numbered.end());  // numerically: 2 before 10
  for (size_t i = 1; i < numbered.size(); ++i)
    if (numbered[i].first == numbered[i - 1].first)  // "1" and "01"
      throw Error(dir, "frame folders " + numbered[i - 1].second.filename().string() + "/ and " +
                           numbered[i].second.filename().string() + "/ have the same number");
  if (numbered.empty())
    throw Error(dir, "no frames: expected numbered subfolders 1/, 2/, ... each with depth.png");

  FrameSet set;
  set.source = dir;
  // Frames are named by their folders' numbers, so a gap loses nothing; it may still be a
  // folder that did not get copied.
  std::vector<std::string> gaps;
  unsigned long long missing = 0;
  for (size_t i = 0; i < numbered.size(); ++i) {
    const unsigned long long expected = i == 0 ? 1 : numbered[i - 1].first + 1;
    if (numbered[i].first <= expected) continue;
    missing += numbered[i].first - expected;
    gaps.push_back(numbered[i].first == expected + 1
                       ? std::to_string(expected)
                       : std::to_string(expected) + "-" + std::to_string(numbered[i].first - 1));
  }
  if (!gaps.empty()) {
    std::string list;
    for (size_t i = 0; i < gaps.size() && i < 5; ++i) list += (i ? ", " : "") + gaps[i];
    if (gaps.size() > 5) list += ", ...";
    set.notices.push_back(
        (missing == 1 ? "frame folder " + list + " is" : "frame folders " + list + " are") +
        " missing from " + dir + " (" + std::to_string(numbered.size()) +
        (numbered.size() == 1 ? " frame" : " frames") + " read, numbered " +
        std::to_string(numbered.front().first) + " to " + std::to_string(numbered.back().first) +
        ")");
  }
  for (const auto& [number, sub] : numbered) {
    FrameSpec s;
    s.name = "frame " + sub.filename().string();
    s.where = s.name;
    s.camera = camera;
    s.intrinsics_path = intrinsics_path;
    s.depth_path = (sub / "depth.png").string();
    require_reachable(s.depth_path);
    if (!fs::exists(s.depth_path, ec))
      throw Error(s.depth_path, "missing: every numbered frame folder needs a depth.png" +
                                    case_hint(s.depth_path));
    // Optional files: absent is fine; present but unreachable (a dangling or looping link) is
    // an error, not silently "absent" (a frame would be segmented instead of masked).
    // (sub is passed in: a lambda capturing a structured binding needs clang 16.)
    const auto optional_file = [](const fs::path& folder, const char* name) {
      const fs::path f = folder / name;
      std::error_code lec;
      if (!fs::exists(fs::symlink_status(f, lec))) return std::string();
      if (!fs::exists(f, lec))
        throw Error(f.string(), "is there but cannot be reached (a broken link?)");
      return f.string();
    };
    s.mask_path = optional_file(sub, "mask.png");
    s.pose_path = optional_file(sub, "pose.json");
    for (const auto& [got, name, instead] :
         {std::tuple(&s.mask_path, "mask.png", "the hand is segmented from the depth instead"),
          std::tuple(&s.pose_path, "pose.json", "the pose comes from the initializer instead")})
      if (got->empty())
        if (const std::string v = case_variant(sub, name); !v.empty())
          set.notices.push_back((sub / v).string() +
                                " is not read (file names are case-sensitive: " + name + "); " +
                                instead);
    depth_files.check(s, dir);
    set.frames.push_back(load_frame_held(s, dir, set));
  }
  note_identical_frames(set);
  return set;
}

FrameSet load_frames(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return load_frame_folder(path);
  return load_frame_manifest(path);
}

std::optional<double> hand_distance_m(const DepthImage& depth, const LabelImage* mask) {
  std::vector<float> z;
  for (size_t i = 0; i < depth.depth.size(); ++i) {
    const float d = depth.depth[i];
    if (d > 0 && d != kBackgroundDepth && std::isfinite(d) && (!mask || mask->label[i]))
      z.push_back(d);
  }
  if (z.empty()) return std::nullopt;
  const size_t k = mask ? z.size() / 2 : z.size() / 100;
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(k), z.end());
  return z[k];
}

void check_loaded_frame(const LoadedFrame& frame) {
  check_intrinsics(frame.camera, frame.name + " (intrinsics)");
  check_depth_image(frame.depth, frame.camera.width, frame.camera.height,
                    frame.name + " (depth image, against its intrinsics)");
  if (frame.mask)
    check_label_image(*frame.mask, frame.camera.width, frame.camera.height,
                      frame.name + " (mask, against its intrinsics)");
  if (frame.initial_pose) check_pose_finite(*frame.initial_pose, frame.name + " (initial pose)");
}

Handedness frame_set_handedness(const FrameSet& set, const std::string& advice) {
  if (set.frames.empty()) throw Error(set.source, "no frames");
  const LoadedFrame& first = set.frames.front();
  for (const LoadedFrame& f : set.frames)
    if (f.camera.handedness != first.camera.handedness)
      throw Error(set.source, f.name + "'s intrinsics say a different hand (" +
                                  handedness_name(f.camera.handedness) + ") than " + first.name +
                                  "'s (" + handedness_name(first.camera.handedness) + "); " +
                                  advice);
  return first.camera.handedness;
}

}  // namespace glove
