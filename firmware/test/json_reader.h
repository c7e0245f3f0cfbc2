// A small JSON reader for the tests: enough to load docs/protocol/vectors.json (objects, arrays,
// strings, integers, booleans, null). Test-only: the firmware itself never parses JSON.
//
// Strings are returned as bytes: vectors.json writes command inputs as strings whose code points
// 0..255 are the bytes to send ("\u00ff" is the byte 0xFF), so \uXXXX escapes above 0xFF are an
// error here rather than being turned into UTF-8.
#ifndef JSON_READER_H
#define JSON_READER_H

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace json {

class Value {
 public:
  enum class Kind { Null, Bool, Number, String, Array, Object };

  Kind kind = Kind::Null;
  bool boolean = false;
  double number = 0;
  std::string string;
  std::vector<Value> array;
  std::map<std::string, Value> object;

  bool has(const std::string &key) const { return kind == Kind::Object && object.count(key) != 0; }
  const Value &operator[](const std::string &key) const;
  const Value &operator[](size_t i) const;
  size_t size() const { return kind == Kind::Array ? array.size() : object.size(); }
  int64_t as_int() const;
  const std::string &as_string() const;
  std::vector<int64_t> as_ints() const;
};

// Parse text; throws std::runtime_error with the byte offset on malformed input.
Value parse(const std::string &text);
// Read and parse a file; throws if it cannot be read.
Value load(const std::string &path);

}  // namespace json

#endif  // JSON_READER_H
