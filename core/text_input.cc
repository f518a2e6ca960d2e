#include "core/text_input.h"

#include "core/error.h"

namespace glint {

bool StripUtf8Bom(std::string* text) {
  if (text->size() < 3 || text->compare(0, 3, "\xEF\xBB\xBF") != 0) return false;
  text->erase(0, 3);
  return true;
}

std::string WithoutUtf8Bom(const std::string& text) {
  std::string out = text;
  StripUtf8Bom(&out);
  return out;
}

void CheckJsonNesting(const std::string& text, const std::string& source, int max_depth) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character cannot end the string
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth)
        throw Error(source + ": JSON byte " + std::to_string(i) + ": arrays and objects nest deeper than " +
                    std::to_string(max_depth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

}  // namespace glint
