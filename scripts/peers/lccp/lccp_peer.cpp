// PCL supervoxels + LCCP (Stein et al., CVPR 2014) as a peer of the exograsp detector.
//
// For each 16-bit depth PNG: back-projects the pixels with depth in [z_min, z_max] (eq. 3 of the
// paper the detector follows: x = (u - cx) z / fx, y = (v - cy) z / fy), removes the largest
// plane (pcl::SACSegmentation, RANSAC, the table), runs pcl::SupervoxelClustering +
// pcl::LCCPSegmentation on the points on the camera side of the plane and writes a 16-bit label
// PNG in the depth frame's pixel grid:
//
//   0 no point, 1 table plane, 2 background (beyond the plane, or left unlabelled by the
//   supervoxels), 10 + k segment k (k = 0 the largest)
//
// and a CSV of per-frame wall times (steady clock, from the cloud build to the label image, file
// I/O excluded). See README.md beside this file.

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <png.h>

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

namespace fs = std::filesystem;
using PointT = pcl::PointXYZRGBA;
using Clock = std::chrono::steady_clock;

struct Options {
  // Supervoxels (VCCS, Papon et al. 2013); the values of Stein et al. 2014 / PCL's LCCP example.
  float voxel_resolution_m = 0.0075f;
  float seed_resolution_m = 0.03f;
  float color_importance = 0.0f;
  float spatial_importance = 1.0f;
  float normal_importance = 4.0f;
  bool use_single_camera_transform = false;
  bool use_supervoxel_refinement = false;
  // LCCP.
  float concavity_tolerance_deg = 10.0f;
  float smoothness_threshold = 0.1f;
  std::uint32_t min_segment_size = 0;
  bool use_extended_convexity = false;
  bool use_sanity_criterion = false;
  // Cloud and plane (the detector's defaults: crates/core/src/config.rs).
  double z_min_mm = 200.0;
  double z_max_mm = 10000.0;
  double plane_threshold_mm = 10.0;
  int plane_max_iterations = 1000;
  // Input.
  std::string intrinsics_file;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  bool have_intrinsics_flags = false;
  double mm_per_unit = 0;  // 0: from the intrinsics file, else 1
  int repeat = 1;
  std::string out_dir;
  std::vector<std::string> inputs;
};

struct Intrinsics {
  double fx, fy, cx, cy;
  double mm_per_unit = 1.0;
  std::vector<std::uint16_t> invalid;
};

[[noreturn]] void fail(const std::string& msg) { throw std::runtime_error(msg); }

// ---- PNG ---------------------------------------------------------------------------------------

struct Gray16 {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint16_t> data;
};

Gray16 read_depth_png(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path + ": cannot open");
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(f);
    fail(path + ": not a readable PNG");
  }
  png_init_io(png, f);
  png_read_info(png, info);
  Gray16 img;
  img.width = png_get_image_width(png, info);
  img.height = png_get_image_height(png, info);
  int bit_depth = png_get_bit_depth(png, info);
  int colour = png_get_color_type(png, info);
  if (colour != PNG_COLOR_TYPE_GRAY || bit_depth != 16) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(f);
    fail(path + ": expected a 16-bit single-channel depth PNG, got bit depth " +
         std::to_string(bit_depth) + ", colour type " + std::to_string(colour));
  }
  std::vector<png_byte> row(png_get_rowbytes(png, info));
  img.data.resize(std::size_t(img.width) * img.height);
  for (std::uint32_t v = 0; v < img.height; ++v) {
    png_read_row(png, row.data(), nullptr);
    for (std::uint32_t u = 0; u < img.width; ++u)  // PNG is big-endian
      img.data[std::size_t(v) * img.width + u] = std::uint16_t(row[2 * u] << 8 | row[2 * u + 1]);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  std::fclose(f);
  return img;
}

void write_label_png(const std::string& path, const Gray16& img) {
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) fail(tmp + ": cannot create");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    fail(tmp + ": PNG write failed");
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, img.width, img.height, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  std::vector<png_byte> row(std::size_t(img.width) * 2);
  for (std::uint32_t v = 0; v < img.height; ++v) {
    for (std::uint32_t u = 0; u < img.width; ++u) {
      std::uint16_t l = img.data[std::size_t(v) * img.width + u];
      row[2 * u] = png_byte(l >> 8);
      row[2 * u + 1] = png_byte(l & 0xff);
    }
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(f) != 0) fail(tmp + ": write failed");
  fs::rename(tmp, path);
}

// ---- intrinsics (the repository's JSON forms: crates/io/src/intrinsics.rs) ---------------------

bool glob_match(const std::string& pat, const std::string& name, std::size_t i = 0,
                std::size_t j = 0) {
  if (i == pat.size()) return j == name.size();
  if (pat[i] == '*') {
    for (std::size_t k = j; k <= name.size(); ++k)
      if (glob_match(pat, name, i + 1, k)) return true;
    return false;
  }
  return j < name.size() && (pat[i] == '?' || pat[i] == name[j]) &&
         glob_match(pat, name, i + 1, j + 1);
}

double number(const boost::property_tree::ptree& t, const std::string& key,
              const std::string& file) {
  auto v = t.get_optional<double>(key);
  if (!v || !std::isfinite(*v)) fail(file + ": `" + key + "`: expected a number");
  return *v;
}

Intrinsics entry_intrinsics(const boost::property_tree::ptree& e, const std::string& file) {
  Intrinsics k;
  k.fx = number(e, "fx", file);
  k.fy = number(e, "fy", file);
  if (e.count("cx")) {
    k.cx = number(e, "cx", file);
    k.cy = number(e, "cy", file);
  } else if (e.count("ppx")) {  // RealSense
    k.cx = number(e, "ppx", file);
    k.cy = number(e, "ppy", file);
    if (e.count("depth_scale")) k.mm_per_unit = number(e, "depth_scale", file) * 1000.0;
  } else if (e.count("x_offset")) {  // UOIS camera_params.json
    k.cx = number(e, "x_offset", file);
    k.cy = number(e, "y_offset", file);
  } else {
    fail(file + ": expected cx/cy, ppx/ppy or x_offset/y_offset");
  }
  if (e.count("mm_per_unit")) k.mm_per_unit = number(e, "mm_per_unit", file);
  if (e.count("depth_unit_m")) k.mm_per_unit = number(e, "depth_unit_m", file) * 1000.0;
  if (auto inv = e.get_child_optional("invalid"))
    for (auto& x : *inv) k.invalid.push_back(x.second.get_value<std::uint16_t>());
  if (!(k.fx > 0 && k.fy > 0 && k.mm_per_unit > 0)) fail(file + ": fx, fy, depth unit must be > 0");
  return k;
}

// The intrinsics of one frame: the shared form's first entry whose `files` glob (first token)
// matches the frame's name, or a single-camera object.
Intrinsics intrinsics_for(const std::string& file, const std::string& frame) {
  boost::property_tree::ptree root;
  try {
    boost::property_tree::read_json(file, root);
  } catch (const std::exception& e) {
    fail(file + ": not valid JSON (" + e.what() + ")");
  }
  std::string name = fs::path(frame).filename().string();
  bool is_array = !root.empty() && root.begin()->first.empty();
  if (!is_array) return entry_intrinsics(root, file);
  for (auto& kv : root) {
    std::string files = kv.second.get<std::string>("files", "*");
    files = files.substr(0, files.find_first_of(" \t"));
    if (glob_match(files, name)) return entry_intrinsics(kv.second, file);
  }
  fail(file + ": no entry whose `files` matches " + name);
}

// The files exograsp looks for (crates/io/src/intrinsics.rs, `intrinsics_candidates`), in
// order: NAME.json, NAME.json without a trailing _depth / .depth / -depth, intrinsics.json.
std::string find_intrinsics_file(const std::string& frame) {
  fs::path p(frame);
  std::string stem = p.stem().string();
  std::vector<fs::path> candidates{p.parent_path() / (stem + ".json")};
  for (std::string suffix : {"_depth", ".depth", "-depth"})
    if (stem.size() > suffix.size() &&
        stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
      candidates.push_back(p.parent_path() / (stem.substr(0, stem.size() - suffix.size()) + ".json"));
  candidates.push_back(p.parent_path() / "intrinsics.json");
  std::string looked;
  for (auto& c : candidates) {
    if (fs::is_regular_file(c)) return c.string();
    looked += (looked.empty() ? "" : ", ") + c.string();
  }
  fail(frame + ": no intrinsics file (looked for " + looked +
       "; or pass --intrinsics FILE / --fx --fy --cx --cy)");
}

// ---- frames ------------------------------------------------------------------------------------

// Depth PNGs of a folder, as exograsp lists them (crates/io/src/frames.rs): names containing
// `depth`, not `label` or `mask` (case-insensitive), not hidden.
bool is_depth_png(const fs::path& p) {
  std::string n = p.filename().string();
  std::string lower = n;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  if (n.empty() || n[0] == '.' || p.extension() != ".png") return false;
  if (lower.find("label") != std::string::npos || lower.find("mask") != std::string::npos)
    return false;
  return lower.find("depth") != std::string::npos;
}

// The label file name of a depth frame, as the evaluator expects it
// (crates/eval/src/loader.rs, `label_path_for`): NAME_depth.EXT -> NAME_label.png,
// NAME.EXT -> NAME_label.png.
std::string label_name_for(const fs::path& depth) {
  std::string stem = depth.stem().string();
  const std::string suffix = "_depth";
  if (stem.size() > suffix.size() &&
      stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
    stem.resize(stem.size() - suffix.size());
  return stem + "_label.png";
}

// Natural order (digit runs by value), as exograsp_io lists frames.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit((unsigned char)a[i]) && std::isdigit((unsigned char)b[j])) {
      std::size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit((unsigned char)a[i2])) ++i2;
      while (j2 < b.size() && std::isdigit((unsigned char)b[j2])) ++j2;
      std::string x = a.substr(i, i2 - i), y = b.substr(j, j2 - j);
      x.erase(0, std::min(x.find_first_not_of('0'), x.size()));
      y.erase(0, std::min(y.find_first_not_of('0'), y.size()));
      if (x.size() != y.size()) return x.size() < y.size();
      if (x != y) return x < y;
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::vector<fs::path> list_frames(const std::vector<std::string>& inputs) {
  std::vector<fs::path> out;
  for (auto& in : inputs) {
    fs::path p(in);
    if (fs::is_directory(p)) {
      std::vector<fs::path> here;
      for (auto& e : fs::directory_iterator(p))
        if (e.is_regular_file() && is_depth_png(e.path())) here.push_back(e.path());
      if (here.empty()) fail(in + ": no depth PNGs (names containing `depth`, not `label` or `mask`)");
      std::sort(here.begin(), here.end(), [](const fs::path& a, const fs::path& b) {
        return natural_less(a.filename().string(), b.filename().string());
      });
      out.insert(out.end(), here.begin(), here.end());
    } else if (fs::is_regular_file(p)) {
      out.push_back(p);
    } else {
      fail(in + ": no such file or directory");
    }
  }
  return out;
}

// ---- the method --------------------------------------------------------------------------------

struct FrameResult {
  Gray16 labels;
  std::size_t points = 0, plane_inliers = 0, above_plane = 0, supervoxels = 0, segments = 0;
  double cloud_ms = 0, plane_ms = 0, supervoxel_ms = 0, lccp_ms = 0, total_ms = 0;
};

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

FrameResult segment_frame(const Gray16& depth, const Intrinsics& k, const Options& o) {
  FrameResult r;
  const auto t0 = Clock::now();
  // Cloud: valid pixels in [z_min, z_max], metres (PCL's parameters are in metres).
  pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  std::vector<std::uint32_t> pixel;  // pixel index of each point
  cloud->reserve(depth.data.size());
  pixel.reserve(depth.data.size());
  for (std::uint32_t v = 0; v < depth.height; ++v) {
    for (std::uint32_t u = 0; u < depth.width; ++u) {
      std::uint16_t d = depth.data[std::size_t(v) * depth.width + u];
      if (d == 0 || std::find(k.invalid.begin(), k.invalid.end(), d) != k.invalid.end()) continue;
      double z_mm = d * k.mm_per_unit;
      if (z_mm < o.z_min_mm || z_mm > o.z_max_mm) continue;
      PointT p;
      p.z = float(z_mm / 1000.0);
      p.x = float((u - k.cx) * p.z / k.fx);
      p.y = float((v - k.cy) * p.z / k.fy);
      p.r = p.g = p.b = 0;
      p.a = 255;
      cloud->push_back(p);
      pixel.push_back(v * depth.width + u);
    }
  }
  r.points = cloud->size();
  r.labels.width = depth.width;
  r.labels.height = depth.height;
  r.labels.data.assign(depth.data.size(), 0);
  const auto t1 = Clock::now();
  r.cloud_ms = ms_between(t0, t1);
  if (cloud->size() < 3) {
    r.total_ms = ms_between(t0, Clock::now());
    return r;
  }

  // Table: the largest plane, RANSAC.
  pcl::SACSegmentation<PointT> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(o.plane_threshold_mm / 1000.0);
  sac.setMaxIterations(o.plane_max_iterations);
  sac.setInputCloud(cloud);
  pcl::ModelCoefficients coeff;
  pcl::PointIndices inliers;
  sac.segment(inliers, coeff);
  pcl::PointCloud<PointT>::Ptr above(new pcl::PointCloud<PointT>);
  std::vector<std::uint32_t> above_pixel;
  if (inliers.indices.empty() || coeff.values.size() != 4) {
    // No plane: everything goes to LCCP.
    *above = *cloud;
    above_pixel = pixel;
  } else {
    // Orient the normal towards the camera (the origin): n . 0 + d > 0.
    double a = coeff.values[0], b = coeff.values[1], c = coeff.values[2], dd = coeff.values[3];
    if (dd < 0) { a = -a; b = -b; c = -c; dd = -dd; }
    const double tau = o.plane_threshold_mm / 1000.0;
    above->reserve(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      const PointT& p = (*cloud)[i];
      double s = a * p.x + b * p.y + c * p.z + dd;
      std::uint16_t& l = r.labels.data[pixel[i]];
      if (std::abs(s) <= tau) {
        l = 1;
        ++r.plane_inliers;
      } else if (s > 0) {
        above->push_back(p);
        above_pixel.push_back(pixel[i]);
      } else {
        l = 2;  // beyond the table (floor seen past its edge)
      }
    }
  }
  r.above_plane = above->size();
  const auto t2 = Clock::now();
  r.plane_ms = ms_between(t1, t2);

  if (above->size() >= 3) {
    pcl::SupervoxelClustering<PointT> super(o.voxel_resolution_m, o.seed_resolution_m);
    super.setUseSingleCameraTransform(o.use_single_camera_transform);
    super.setInputCloud(above);
    super.setColorImportance(o.color_importance);
    super.setSpatialImportance(o.spatial_importance);
    super.setNormalImportance(o.normal_importance);
    std::map<std::uint32_t, pcl::Supervoxel<PointT>::Ptr> clusters;
    super.extract(clusters);
    if (o.use_supervoxel_refinement) super.refineSupervoxels(2, clusters);
    std::multimap<std::uint32_t, std::uint32_t> adjacency;
    super.getSupervoxelAdjacency(adjacency);
    r.supervoxels = clusters.size();
    const auto t3 = Clock::now();
    r.supervoxel_ms = ms_between(t2, t3);

    pcl::LCCPSegmentation<PointT> lccp;
    lccp.setConcavityToleranceThreshold(o.concavity_tolerance_deg);
    lccp.setSanityCheck(o.use_sanity_criterion);
    lccp.setSmoothnessCheck(true, o.voxel_resolution_m, o.seed_resolution_m,
                            o.smoothness_threshold);
    lccp.setKFactor(o.use_extended_convexity ? 1 : 0);
    lccp.setInputSupervoxels(clusters, adjacency);
    lccp.setMinSegmentSize(o.min_segment_size);
    lccp.segment();
    pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = super.getLabeledCloud();
    lccp.relabelCloud(*labelled);
    // Segments by size, largest first: segment k -> label 10 + k.
    std::map<std::uint32_t, std::size_t> size;
    for (auto& p : *labelled)
      if (p.label != 0) ++size[p.label];
    std::vector<std::pair<std::size_t, std::uint32_t>> order;
    for (auto& [l, n] : size) order.push_back({n, l});
    std::sort(order.begin(), order.end(), [](auto& x, auto& y) {
      return x.first != y.first ? x.first > y.first : x.second < y.second;
    });
    std::map<std::uint32_t, std::uint16_t> code;
    for (std::size_t k2 = 0; k2 < order.size(); ++k2)
      code[order[k2].second] = std::uint16_t(std::min<std::size_t>(10 + k2, 65535));
    r.segments = order.size();
    for (std::size_t i = 0; i < labelled->size(); ++i) {
      std::uint32_t l = (*labelled)[i].label;
      r.labels.data[above_pixel[i]] = l == 0 ? 2 : code[l];
    }
    const auto t4 = Clock::now();
    r.lccp_ms = ms_between(t3, t4);
  }
  r.total_ms = ms_between(t0, Clock::now());
  return r;
}

// ---- command line ------------------------------------------------------------------------------

const char* USAGE = R"(usage: lccp_peer --out DIR [options] FRAME_OR_DIR...

Segments 16-bit depth PNGs with PCL supervoxels + LCCP; writes DIR/NAME_label.png per frame
(0 no point, 1 table, 2 background, 10+k segment k) and DIR/timing.csv.

  --out DIR                    output folder (created)
  --intrinsics FILE            intrinsics JSON for every frame (default: NAME.json or
                               intrinsics.json beside each frame)
  --fx F --fy F --cx F --cy F  intrinsics on the command line instead
  --mm-per-unit M              depth unit (default: the intrinsics file's, else 1)
  --z-min-mm MM --z-max-mm MM  depth range (default 200, 10000)
  --plane-threshold-mm MM      RANSAC inlier distance of the table plane (default 10)
  --plane-iterations N         RANSAC iterations (default 1000)
  --voxel-m M --seed-m M       supervoxel voxel / seed resolution (default 0.0075, 0.03)
  --normal-importance W        (default 4) --spatial-importance W (default 1)
  --single-camera-transform    VCCS's depth transform (default off)
  --refine                     supervoxel refinement, 2 iterations (default off)
  --concavity-deg D            LCCP concavity tolerance (default 10)
  --smoothness T               LCCP smoothness threshold (default 0.1)
  --min-segment-size N         LCCP small-segment merge, supervoxels (default 0)
  --extended-convexity         k = 1 (default k = 0)
  --sanity-criterion           LCCP sanity criterion (default off)
  --repeat R                   run each frame R times; timing.csv gets the median (default 1)
)";

Options parse(int argc, char** argv) {
  Options o;
  auto need = [&](int& i) -> std::string {
    if (i + 1 >= argc) fail(std::string(argv[i]) + ": expected a value");
    return argv[++i];
  };
  auto num = [&](int& i) -> double {
    std::string flag = argv[i], s = need(i);
    char* end = nullptr;
    double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != 0 || !std::isfinite(v))
      fail(flag + ": expected a number, got `" + s + "`");
    return v;
  };
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--out") o.out_dir = need(i);
    else if (a == "--intrinsics") o.intrinsics_file = need(i);
    else if (a == "--fx") { o.fx = num(i); o.have_intrinsics_flags = true; }
    else if (a == "--fy") { o.fy = num(i); o.have_intrinsics_flags = true; }
    else if (a == "--cx") { o.cx = num(i); o.have_intrinsics_flags = true; }
    else if (a == "--cy") { o.cy = num(i); o.have_intrinsics_flags = true; }
    else if (a == "--mm-per-unit") o.mm_per_unit = num(i);
    else if (a == "--z-min-mm") o.z_min_mm = num(i);
    else if (a == "--z-max-mm") o.z_max_mm = num(i);
    else if (a == "--plane-threshold-mm") o.plane_threshold_mm = num(i);
    else if (a == "--plane-iterations") o.plane_max_iterations = int(num(i));
    else if (a == "--voxel-m") o.voxel_resolution_m = float(num(i));
    else if (a == "--seed-m") o.seed_resolution_m = float(num(i));
    else if (a == "--normal-importance") o.normal_importance = float(num(i));
    else if (a == "--spatial-importance") o.spatial_importance = float(num(i));
    else if (a == "--single-camera-transform") o.use_single_camera_transform = true;
    else if (a == "--refine") o.use_supervoxel_refinement = true;
    else if (a == "--concavity-deg") o.concavity_tolerance_deg = float(num(i));
    else if (a == "--smoothness") o.smoothness_threshold = float(num(i));
    else if (a == "--min-segment-size") o.min_segment_size = std::uint32_t(num(i));
    else if (a == "--extended-convexity") o.use_extended_convexity = true;
    else if (a == "--sanity-criterion") o.use_sanity_criterion = true;
    else if (a == "--repeat") o.repeat = int(num(i));
    else if (a == "-h" || a == "--help") { std::cout << USAGE; std::exit(0); }
    else if (!a.empty() && a[0] == '-') fail("unknown option " + a + "\n" + USAGE);
    else o.inputs.push_back(a);
  }
  if (o.out_dir.empty()) fail(std::string("--out DIR is required\n") + USAGE);
  if (o.inputs.empty()) fail(std::string("no frames given\n") + USAGE);
  if (o.repeat < 1) fail("--repeat: expected at least 1");
  if (o.have_intrinsics_flags && !(o.fx > 0 && o.fy > 0))
    fail("--fx/--fy/--cx/--cy: give all four, fx and fy > 0");
  if (!(o.z_min_mm >= 0 && o.z_max_mm > o.z_min_mm)) fail("--z-min-mm/--z-max-mm: need 0 <= min < max");
  if (!(o.voxel_resolution_m > 0 && o.seed_resolution_m > o.voxel_resolution_m))
    fail("--voxel-m/--seed-m: need 0 < voxel < seed");
  return o;
}

int main(int argc, char** argv) {
  try {
    Options o = parse(argc, argv);
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    std::vector<fs::path> frames = list_frames(o.inputs);
    fs::create_directories(o.out_dir);
    fs::path csv_path = fs::path(o.out_dir) / "timing.csv";
    std::ofstream csv(csv_path);
    if (!csv) fail(csv_path.string() + ": cannot create");
    csv << "frame,width,height,points,plane_inliers,above_plane,supervoxels,segments,"
           "cloud_ms,plane_ms,supervoxel_ms,lccp_ms,total_ms\n";
    for (auto& f : frames) {
      Intrinsics k;
      if (o.have_intrinsics_flags) {
        k = Intrinsics{o.fx, o.fy, o.cx, o.cy, 1.0, {}};
      } else {
        std::string file = o.intrinsics_file.empty() ? find_intrinsics_file(f.string())
                                                     : o.intrinsics_file;
        k = intrinsics_for(file, f.string());
      }
      if (o.mm_per_unit > 0) k.mm_per_unit = o.mm_per_unit;
      Gray16 depth = read_depth_png(f.string());
      std::vector<FrameResult> runs;
      for (int i = 0; i < o.repeat; ++i) runs.push_back(segment_frame(depth, k, o));
      std::vector<double> totals;
      for (auto& r : runs) totals.push_back(r.total_ms);
      std::sort(totals.begin(), totals.end());
      const FrameResult& r = runs.back();
      double median = totals[totals.size() / 2];
      if (totals.size() % 2 == 0) median = 0.5 * (totals[totals.size() / 2 - 1] + median);
      write_label_png((fs::path(o.out_dir) / label_name_for(f)).string(), r.labels);
      csv << f.filename().string() << ',' << depth.width << ',' << depth.height << ','
          << r.points << ',' << r.plane_inliers << ',' << r.above_plane << ',' << r.supervoxels
          << ',' << r.segments << ',' << r.cloud_ms << ',' << r.plane_ms << ','
          << r.supervoxel_ms << ',' << r.lccp_ms << ',' << median << '\n';
      std::cerr << f.filename().string() << ": " << r.points << " points, " << r.plane_inliers
                << " on the plane, " << r.supervoxels << " supervoxels, " << r.segments
                << " segments, " << median << " ms\n";
    }
    csv.close();
    if (!csv) fail(csv_path.string() + ": write failed");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "lccp_peer: " << e.what() << '\n';
    return 2;
  }
}
