#pragma once
// The three tiers of errors (STYLE.md, habit 8):
//  - a bug in our code: GLINT_CHECK fails loudly with file and line (std::logic_error);
//  - a bad file or configuration: glint::Error, whose message names the file, the field or offset,
//    and what was expected; the apps print it and exit non-zero;
//  - an expected failure (parallel rays, a dropped frame): a normal return value, never an exception.

#include <sstream>
#include <stdexcept>
#include <string>

namespace glint {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {
[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const std::string& msg);
}  // namespace internal

}  // namespace glint

#define GLINT_CHECK(cond)                                                       \
  do {                                                                          \
    if (!(cond)) ::glint::internal::CheckFailed(#cond, __FILE__, __LINE__, ""); \
  } while (0)

#define GLINT_CHECK_MSG(cond, msg)                                                      \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::ostringstream glint_check_os_;                                               \
      glint_check_os_ << msg;                                                           \
      ::glint::internal::CheckFailed(#cond, __FILE__, __LINE__, glint_check_os_.str()); \
    }                                                                                   \
  } while (0)
