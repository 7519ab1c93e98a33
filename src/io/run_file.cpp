#include "talus/io/run_file.hpp"

#include <hdf5.h>

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string_view>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/io/run_layout.hpp"
#include "talus/laws/registry.hpp"

namespace talus::io {

namespace {

namespace L = layout;
constexpr const char* kKind = "talus output file";

std::string sanitized_wall_name(std::string name, std::size_t k) {
  if (name.empty()) name = "wall_" + std::to_string(k);
  std::replace(name.begin(), name.end(), '/', '_');
  return name;
}

int find_name(const std::vector<std::string>& names, const std::string& n) {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == n) return static_cast<int>(k);
  return -1;
}

/// The file, open read-only, after the checks of RunFile's constructor.
hid_t open_run_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    std::string m = path;
    m += ": not found (expected the HDF5 output file of a talus run)";
    throw InputError(m);
  }
  h5::QuietErrors quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    std::string m = path;
    m += ": not an HDF5 file (expected the output file of a talus run)";
    throw InputError(m);
  }
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    std::string m = "cannot open ";
    m += path;
    throw RuntimeError(m);
  }
  return f;
}

}  // namespace

Real RunBox::min_image(Real dx) const {
  return periodic && period > 0 ? dx - period * std::round(dx / period) : dx;
}

const contacts::PairLaw* RunLaws::law(int a, int b) const {
  const int m = static_cast<int>(materials.size());
  if (a < 0 || b < 0 || a >= m || b >= m) return nullptr;
  const contacts::PairLaw& l = laws[static_cast<std::size_t>(a * m + b)];
  return l.defined ? &l : nullptr;
}

RunFile::RunFile(const std::string& path)
    : file_(open_run_file(path), H5Fclose), reader_{file_.get(), path, kKind} {}

std::vector<Real> RunFile::radii() const {
  return reader_.read_rows<double>(L::disk(L::kRadius), H5T_NATIVE_DOUBLE);
}

std::vector<int> RunFile::disk_materials(std::size_t n) const {
  const std::string material = L::disk(L::kMaterial);
  if (!reader_.has(material)) return std::vector<int>(n, 0);
  return reader_.read_rows<int>(material, H5T_NATIVE_INT);
}

std::vector<std::int64_t> RunFile::frame_steps() const {
  return reader_.read_rows<std::int64_t>(L::disk_series(L::kPosition, L::kStep), H5T_NATIVE_INT64);
}

RunBox RunFile::box() const {
  RunBox box;
  if (reader_.has_attr(L::kBox, L::kBoundaryAttribute)) {
    const auto b = reader_.attr_strings(L::kBox, L::kBoundaryAttribute);
    box.periodic = !b.empty() && b[0] == L::kPeriodic;
  }
  if (box.periodic) {
    const auto r = reader_.attr_f64_array(L::kBox, L::kXRangeAttribute);
    if (r.size() != 2 || !(r[1] > r[0]))
      bad(std::string("'/") + L::kBox + "' has a bad " + L::kXRangeAttribute);
    box.x_min = r[0];
    box.period = r[1] - r[0];
  }
  return box;
}

std::vector<std::string> RunFile::material_names() const {
  if (!reader_.has_attr(L::kParameters, L::kMaterialsAttribute)) return {};
  return reader_.attr_strings(L::kParameters, L::kMaterialsAttribute);
}

std::vector<std::string> RunFile::wall_names() const {
  std::vector<std::string> walls;
  if (reader_.has_attr(L::kParameters, L::kWallNamesAttribute)) {
    const auto names = reader_.attr_strings(L::kParameters, L::kWallNamesAttribute);
    for (std::size_t k = 0; k < names.size(); ++k)
      walls.push_back(sanitized_wall_name(names[k], k));
  }
  return walls;
}

RunLaws RunFile::laws(std::vector<std::string> materials,
                      const std::vector<std::string>& walls) const {
  const std::string text = reader_.text(L::kScene);
  toml::table scene;
  try {
    scene = toml::parse(std::string_view(text), std::string_view(L::kScene));
  } catch (const toml::parse_error& e) {
    std::string m = "the scene text '/";
    m += L::kScene;
    m += "' is not valid TOML: ";
    m += e.description();
    bad(m);
  }
  RunLaws out;
  out.materials = std::move(materials);
  if (out.materials.empty()) {
    if (const auto* ms = scene["materials"].as_array())
      for (const auto& m : *ms)
        if (const auto* t = m.as_table())
          out.materials.push_back((*t)["name"].value_or(std::string()));
  }
  const std::size_t m = out.materials.size();
  out.laws.assign(m * m, contacts::PairLaw{});
  if (const auto* ls = scene["laws"].as_array()) {
    for (const auto& node : *ls) {
      const auto* t = node.as_table();
      if (!t) continue;
      const int a = find_name(out.materials, (*t)["a"].value_or(std::string()));
      const int b = find_name(out.materials, (*t)["b"].value_or(std::string()));
      if (a < 0 || b < 0) {
        log::warning(path() + ": a [[laws]] entry of the scene names an unknown material");
        continue;
      }
      contacts::PairLaw l;
      laws::for_each_parameter(l, [&](const auto& p, Real& value) {
        value = (*t)[p.key].value_or(value);  // the resolved text has every key
      });
      l.defined = true;
      out.laws[static_cast<std::size_t>(a) * m + static_cast<std::size_t>(b)] = l;
      out.laws[static_cast<std::size_t>(b) * m + static_cast<std::size_t>(a)] = l;
      out.any = true;
    }
  }
  // Wall materials: parameters/walls/<name> attribute `material`, else the scene's [[walls]].
  const auto* scene_walls = scene["walls"].as_array();
  out.wall_material.assign(walls.size(), -1);
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const std::string g = L::wall_geometry(walls[w]);
    if (reader_.has_attr(g, L::kWallMaterialAttribute)) {
      out.wall_material[w] = static_cast<int>(reader_.attr_i64(g, L::kWallMaterialAttribute));
    } else if (scene_walls && w < scene_walls->size()) {
      if (const auto* t = (*scene_walls)[w].as_table())
        out.wall_material[w] = find_name(out.materials, (*t)["material"].value_or(std::string()));
    }
  }
  return out;
}

std::vector<std::int64_t> RunFile::observable_steps() const {
  const std::string steps = L::observable(L::kFirstObservable, L::kStep);
  if (!reader_.has(steps)) return {};
  return reader_.read_rows<std::int64_t>(steps, H5T_NATIVE_INT64);
}

std::vector<ContactSnapshot> RunFile::contact_snapshots(
    const std::vector<std::int64_t>& frame_steps) const {
  std::map<std::int64_t, std::size_t> frame_of_step;
  for (std::size_t f = 0; f < frame_steps.size(); ++f) frame_of_step.emplace(frame_steps[f], f);
  std::vector<ContactSnapshot> out;
  for (const std::string& name : reader_.children(L::kContactFrames)) {
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) {
      log::warning(path() + ": ignoring '/" + L::contact_frame(name) + "' (not NNNNNN)");
      continue;
    }
    ContactSnapshot s;
    s.index = std::stoll(name);
    s.group = L::contact_frame(name);
    s.step = reader_.attr_i64(s.group, L::kStepAttribute);
    s.time = reader_.attr_f64(s.group, L::kTimeAttribute);
    const auto it = frame_of_step.find(s.step);
    if (it != frame_of_step.end()) s.frame = it->second;
    out.push_back(s);
  }
  std::sort(out.begin(), out.end(),
            [](const ContactSnapshot& a, const ContactSnapshot& b) { return a.index < b.index; });
  return out;
}

}  // namespace talus::io
