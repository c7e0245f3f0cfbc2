// docs/protocol/vectors.json for the tests: the one file of test vectors firmware and host share.
#ifndef VECTORS_H
#define VECTORS_H

#include <string>
#include <vector>

#include "json_reader.h"

namespace vectors {

// The parsed vectors.json. Found from $GLOVE_VECTORS, else relative to this source file
// (firmware/test/ -> docs/protocol/), else relative to the working directory (PlatformIO runs from
// the project root).
const json::Value &all();
std::string path();
// "a5ff.." -> bytes
std::vector<uint8_t> hex(const std::string &text);
// Names of the entries of a section, for parametrised tests.
std::vector<std::string> names(const std::string &section);
const json::Value &find(const std::string &section, const std::string &name);

}  // namespace vectors

#endif  // VECTORS_H
