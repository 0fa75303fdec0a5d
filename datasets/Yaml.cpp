#include "datasets/Yaml.hpp"

#include <exception>
#include <fstream>
#include <iterator>
#include <string>

#include "datasets/Error.hpp"

namespace keyshape {

cv::FileStorage ReadYaml(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, std::filesystem::exists(path) ? "cannot open the file" : "file not found");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path, "cannot read the file");
  if (text.rfind("%YAML", 0) != 0) text = "%YAML:1.0\n" + text;
  try {
    cv::FileStorage storage(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!storage.isOpened()) throw InputError(path, "cannot be parsed as YAML");
    return storage;
  } catch (const InputError&) {
    throw;
  } catch (const cv::Exception& error) {
    throw InputError(path, "not valid YAML: " + error.err);
  } catch (const std::exception& error) {
    throw InputError(path, std::string("not valid YAML (OpenCV's parser failed: ") + error.what() + ")");
  }
}

}  // namespace keyshape
