// scan.json: ParseScanJson, as ScanReader reads it.
#include "datasets/Error.hpp"
#include "datasets/Scan.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(scan_json) {
  try {
    const keyshape::ScanInfo info = keyshape::ParseScanJson(std::string(keyshape::fuzz::View(data, size)), "scan.json");
    // What parses must round-trip: the writer's text reads back as the same info.
    if (!(keyshape::ParseScanJson(keyshape::FormatScanJson(info), "scan.json") == info)) __builtin_trap();
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
