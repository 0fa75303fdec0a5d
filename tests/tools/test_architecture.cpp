// The map (docs/architecture.md) against the code: its library table must equal the build's direct links, and every
// #include of a library's sources and headers must reach only what the table lets it use. So the map cannot drift:
// a new link, a new include of another library or package, or a new library fails here until the map says so.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace keyshape {
namespace {
namespace fs = std::filesystem;

const fs::path kSource = KEYSHAPE_SOURCE_DIR;

std::string Read(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, separator);) parts.push_back(part);
  if (!text.empty() && text.back() == separator) parts.emplace_back();
  return parts;
}

std::string Trim(const std::string& text) {
  const size_t begin = text.find_first_not_of(" \t`");
  const size_t end = text.find_last_not_of(" \t`");
  return begin == std::string::npos ? "" : text.substr(begin, end - begin + 1);
}

/// One row of the map's table.
struct MapRow {
  int order = 0;                 ///< its row: a library uses only libraries of earlier rows
  std::set<std::string> uses;    ///< keyshape libraries it links directly
  std::set<std::string> packages;  ///< external packages it links or includes
};

/// The table of docs/architecture.md whose header starts "| library |": library, folder, uses, packages, why.
std::map<std::string, MapRow> ReadMap() {
  std::map<std::string, MapRow> map;
  std::stringstream in(Read(kSource / "docs" / "architecture.md"));
  bool in_table = false;
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("| library |")) {
      in_table = true;
      continue;
    }
    if (!in_table) continue;
    if (!line.starts_with("|")) break;
    if (line.starts_with("|---") || line.starts_with("| ---")) continue;
    const std::vector<std::string> cells = Split(line.substr(1), '|');
    if (cells.size() < 4) {
      ADD_FAILURE() << "docs/architecture.md: a table row with fewer than 4 cells: " << line;
      continue;
    }
    MapRow row;
    row.order = static_cast<int>(map.size());
    for (const std::string& use : Split(cells[2], ',')) {
      if (Trim(use) != "-" && Trim(use) != "—" && !Trim(use).empty()) row.uses.insert(Trim(use));
    }
    for (const std::string& package : Split(cells[3], ',')) {
      if (Trim(package) != "-" && Trim(package) != "—" && !Trim(package).empty()) row.packages.insert(Trim(package));
    }
    map[Trim(cells[0])] = row;
  }
  return map;
}

/// A library (or the binary) as CMake sees it: KEYSHAPE_TARGETS_FILE, written when the build is configured.
struct Target {
  fs::path source_dir;
  std::vector<fs::path> sources;  ///< absolute
  std::vector<std::string> links;
};

std::map<std::string, Target> ReadTargets() {
  std::map<std::string, Target> targets;
  std::stringstream in(Read(KEYSHAPE_TARGETS_FILE));
  for (std::string line; std::getline(in, line);) {
    const std::vector<std::string> fields = Split(line, '\t');
    if (fields.size() != 5) {
      ADD_FAILURE() << KEYSHAPE_TARGETS_FILE << ": a line without 5 fields: " << line;
      continue;
    }
    Target target;
    target.source_dir = fields[2];
    for (const std::string& source : Split(fields[3], ';')) {
      if (!source.empty()) target.sources.push_back(fs::path(source).is_absolute() ? fs::path(source) : target.source_dir / source);
    }
    for (const std::string& link : Split(fields[4], ';')) {
      if (!link.empty()) target.links.push_back(link);
    }
    targets[fields[0]] = target;
  }
  return targets;
}

/// The keyshape library a link item names (keyshape::label or keyshape_label), or "" for another package's.
std::string OurLibrary(const std::string& link) {
  if (link.starts_with("keyshape::")) return "keyshape_" + link.substr(10);
  if (link.starts_with("keyshape_") || link == "keyshape") return link;
  return "";
}

/// The external package a link item or an include path belongs to, or "" when unknown. Link items are CMake targets
/// or library paths (PCL and LibTorch bring their own dependencies: Boost, FLANN, VTK; c10, kineto).
std::string PackageOf(const std::string& item) {
  static const std::vector<std::pair<std::regex, std::string>> rules = {
      {std::regex("^Eigen3::|^Eigen/|^unsupported/Eigen"), "Eigen"},
      {std::regex("^opencv_|^opencv2/"), "OpenCV"},
      {std::regex("^assimp"), "assimp"},
      {std::regex("^nlohmann"), "nlohmann_json"},
      {std::regex("^PNG::|^png\\.h$"), "PNG"},
      {std::regex("^JPEG::|^jpeglib\\.h$"), "JPEG"},
      {std::regex("^ZLIB::|^zlib\\.h$"), "ZLIB"},
      {std::regex("^urdfdom|^urdf_|^console_bridge"), "urdfdom"},
      {std::regex("^Ceres::|^ceres/"), "Ceres"},
      {std::regex("^CGAL"), "CGAL"},
      {std::regex("^pcl[_/]|^Boost::|^FLANN::|^VTK::"), "PCL"},  // link items: PCL_LIBRARIES brings them
      {std::regex("^boost/|^flann/|^vtk"), "Boost, FLANN or VTK"},
      {std::regex("^octomap/|/liboctoma(p|th)\\.so"), "OctoMap"},
      {std::regex("^torch|^ATen/|^c10|libc10|libtorch|kineto|^caffe2"), "LibTorch"},
      {std::regex("^CLI11::|^CLI/"), "CLI11"},
      {std::regex("^fcl$|^fcl/"), "FCL"},
      {std::regex("^sdformat|^sdf/|^ignition"), "SDFormat"},
  };
  for (const auto& [pattern, package] : rules) {
    if (std::regex_search(item, pattern)) return package;
  }
  return "";
}

/// System and C++ standard headers: no package.
bool SystemHeader(const std::string& header) {
  static const std::set<std::string> posix = {"fcntl.h", "unistd.h", "poll.h", "malloc.h", "immintrin.h", "csetjmp"};
  if (header.find('/') == std::string::npos && header.find('.') == std::string::npos) return true;  // <vector>
  return posix.contains(header) || header.starts_with("sys/") || header.starts_with("netinet/") ||
         header.starts_with("arpa/");
}

/// Every library's (and the binary's) own files: its sources, the header beside each .cpp, and the header-only
/// headers of a folder (or of its internal/) that one target alone builds from.
struct Ownership {
  std::map<std::string, std::vector<fs::path>> files;  ///< target -> its files
  std::map<fs::path, std::string> owner;               ///< header, relative to the source root -> target
};

Ownership Own(const std::map<std::string, Target>& targets) {
  Ownership own;
  std::map<fs::path, std::set<std::string>> folders;  // folder -> the targets with a source there
  for (const auto& [name, target] : targets) {
    for (const fs::path& source : target.sources) {
      own.files[name].push_back(source);
      folders[source.parent_path()].insert(name);
      fs::path header = source;
      header.replace_extension(".hpp");
      if (source.extension() == ".hpp") {
        own.owner[fs::relative(source, kSource)] = name;
      } else if (fs::exists(header)) {
        own.files[name].push_back(header);
        own.owner[fs::relative(header, kSource)] = name;
      }
    }
  }
  // A folder's internal/ without sources of its own holds helpers of the folder's library.
  for (auto [folder, names] : std::map(folders)) {
    if (fs::is_directory(folder / "internal") && !folders.contains(folder / "internal")) folders[folder / "internal"] = names;
  }
  for (const auto& [folder, names] : folders) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      const fs::path relative = fs::relative(entry.path(), kSource);
      if (entry.path().extension() != ".hpp" || own.owner.contains(relative)) continue;
      EXPECT_EQ(names.size(), 1u) << relative << " has no .cpp and its folder builds several libraries: list it among "
                                  << "its library's sources";
      own.owner[relative] = *names.begin();
      own.files[*names.begin()].push_back(entry.path());
    }
  }
  return own;
}

/// The libraries `name` may reach through the map's arrows (itself included).
std::set<std::string> Reach(const std::map<std::string, MapRow>& map, const std::string& name) {
  std::set<std::string> reached = {name};
  std::vector<std::string> todo = {name};
  while (!todo.empty()) {
    const std::string at = todo.back();
    todo.pop_back();
    if (!map.contains(at)) continue;
    for (const std::string& use : map.at(at).uses) {
      if (reached.insert(use).second) todo.push_back(use);
    }
  }
  return reached;
}

TEST(Architecture, TheMapListsEveryLibraryAndItsArrowsPointUpTheTable) {
  const auto map = ReadMap();
  const auto targets = ReadTargets();
  ASSERT_GE(map.size(), 10u) << "docs/architecture.md: no library table (a header row \"| library | ...\")";
  ASSERT_FALSE(targets.empty());
  for (const auto& [name, target] : targets) EXPECT_TRUE(map.contains(name)) << name << " is built but not in the map";
  for (const auto& [name, row] : map) {
    EXPECT_TRUE(targets.contains(name)) << name << " is in the map but not built";
    for (const std::string& use : row.uses) {
      ASSERT_TRUE(map.contains(use)) << name << " uses " << use << ", which the map does not list";
      EXPECT_LT(map.at(use).order, row.order) << name << " uses " << use << ", listed below it: arrows point up only";
    }
  }
}

TEST(Architecture, EveryLinkIsAnArrowOfTheMapAndEveryArrowALink) {
  const auto map = ReadMap();
  const auto targets = ReadTargets();
  ASSERT_GE(map.size(), 10u) << "docs/architecture.md: no library table";
  ASSERT_GE(targets.size(), 10u) << KEYSHAPE_TARGETS_FILE << ": no targets";
  for (const auto& [name, target] : targets) {
    if (!map.contains(name)) continue;
    const MapRow& row = map.at(name);
    std::set<std::string> linked;
    for (const std::string& link : target.links) {
      const std::string ours = OurLibrary(link);
      if (!ours.empty()) {
        EXPECT_TRUE(row.uses.contains(ours)) << name << " links " << ours << ", which the map does not allow";
        linked.insert(ours);
        continue;
      }
      const std::string package = PackageOf(link);
      if (package.empty()) {
        ADD_FAILURE() << name << " links " << link << ": no package of the map's (teach PackageOf)";
        continue;
      }
      EXPECT_TRUE(row.packages.contains(package)) << name << " links " << link << " (" << package
                                                  << "), which the map does not allow";
    }
    for (const std::string& use : row.uses) {
      EXPECT_TRUE(linked.contains(use)) << "the map says " << name << " uses " << use << ", but it does not link it";
    }
  }
}

TEST(Architecture, EveryIncludeStaysWithinTheMap) {
  const auto map = ReadMap();
  const auto targets = ReadTargets();
  ASSERT_GE(map.size(), 10u) << "docs/architecture.md: no library table";
  ASSERT_GE(targets.size(), 10u) << KEYSHAPE_TARGETS_FILE << ": no targets";
  const Ownership own = Own(targets);
  int includes = 0;
  const std::regex include_line(R"(^\s*#\s*include\s*([<"])([^>"]+)[>"])");
  for (const auto& [name, files] : own.files) {
    if (!map.contains(name)) continue;
    const std::set<std::string> reach = Reach(map, name);
    std::set<std::string> packages_used;
    for (const fs::path& file : files) {
      std::stringstream in(Read(file));
      int line_number = 0;
      for (std::string line; std::getline(in, line);) {
        ++line_number;
        std::smatch match;
        if (!std::regex_search(line, match, include_line)) continue;
        ++includes;
        const std::string header = match[2];
        const std::string where = fs::relative(file, kSource).string() + ":" + std::to_string(line_number);
        if (match[1] == "\"") {
          const auto owner = own.owner.find(fs::path(header));
          if (owner == own.owner.end()) {
            ADD_FAILURE() << where << " includes \"" << header << "\", which no library of the map owns";
          } else {
            EXPECT_TRUE(reach.contains(owner->second)) << where << ": " << name << " includes " << header << " of "
                                                       << owner->second << ", which the map does not let it use";
          }
          continue;
        }
        if (SystemHeader(header)) continue;
        const std::string package = PackageOf(header);
        if (package.empty()) {
          ADD_FAILURE() << where << " includes <" << header << ">: no package of the map's (teach PackageOf)";
          continue;
        }
        packages_used.insert(package);
        EXPECT_TRUE(map.at(name).packages.contains(package)) << where << ": " << name << " includes <" << header
                                                             << "> (" << package << "), which the map does not allow";
      }
    }
    // A package the map allows must be used: linked, or included (header-only ones such as Eigen's).
    std::set<std::string> linked;
    for (const std::string& link : targets.at(name).links) {
      if (OurLibrary(link).empty()) linked.insert(PackageOf(link));
    }
    for (const std::string& package : map.at(name).packages) {
      EXPECT_TRUE(packages_used.contains(package) || linked.contains(package))
          << "the map says " << name << " uses " << package << ", but it neither links nor includes it";
    }
  }
  EXPECT_GT(includes, 500) << "the sources' #include lines were not read";
}

TEST(Architecture, ThePlannerLibraryCarriesNeitherTrainingNorEvaluationNorTheWholeStages) {
  const auto map = ReadMap();
  ASSERT_GE(map.size(), 10u) << "docs/architecture.md: no library table";
  ASSERT_TRUE(map.contains("keyshape_infer"));
  const std::set<std::string> reach = Reach(map, "keyshape_infer");
  for (const char* kept_out : {"keyshape_train", "keyshape_eval", "keyshape_label", "keyshape_voxelize",
                               "keyshape_reconstruct", "keyshape_sim", "keyshape_pipeline", "keyshape_report"}) {
    EXPECT_FALSE(reach.contains(kept_out)) << "keyshape_infer reaches " << kept_out;
  }
  // The planning side reads bundles through infer and links neither the trainer nor eval.
  ASSERT_TRUE(map.contains("keyshape_plan"));
  const std::set<std::string> plan_reach = Reach(map, "keyshape_plan");
  for (const char* kept_out : {"keyshape_train", "keyshape_eval", "keyshape_label", "keyshape_pipeline", "keyshape_report"}) {
    EXPECT_FALSE(plan_reach.contains(kept_out)) << "keyshape_plan reaches " << kept_out;
  }
  EXPECT_TRUE(plan_reach.contains("keyshape_infer"));
  for (const auto& [name, row] : map) {
    if (name != "keyshape_train" && name != "keyshape_infer") {
      EXPECT_FALSE(row.packages.contains("LibTorch")) << name << ": only train and infer see LibTorch";
    }
  }
}

}  // namespace
}  // namespace keyshape
