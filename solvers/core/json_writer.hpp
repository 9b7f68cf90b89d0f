// JsonWriter: a minimal streaming JSON writer (objects, arrays, strings, numbers, null).
#pragma once

#include <string>
#include <vector>

namespace mapf {

// Builds compact JSON text. The caller pairs begin/end calls; keys go before values
// inside objects. Strings are escaped; invalid UTF-8 bytes are replaced with '?';
// non-finite doubles are written as null.
class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(const std::string& name);
  JsonWriter& value(const std::string& text);
  JsonWriter& value(const char* text);
  JsonWriter& value(long number);
  JsonWriter& value(int number);
  JsonWriter& value(double number);
  JsonWriter& value(bool flag);
  JsonWriter& null();

  const std::string& str() const { return out_; }

 private:
  void before_value();
  void write_string(const std::string& text);

  std::string out_;
  // Per open container: true until its first element has been written.
  std::vector<bool> first_;
  bool after_key_ = false;
};

// The JSON string literal (with quotes) for `text`.
std::string json_quote(const std::string& text);

}  // namespace mapf
