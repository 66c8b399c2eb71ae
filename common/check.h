// The three failure channels of STYLE.md, the first two of them here:
//  - ONAV_CHECK(cond): a bug in onav. Always on; aborts with file, line and the condition.
//  - onav::Error: bad input at a boundary (a file, a command line, a request). The message
//    names the thing and what is wrong with it; the boundary catches it.
#pragma once

#include <stdexcept>
#include <string>

namespace onav {

// Bad input at a boundary: the message names the thing and the problem
// ("scene.glb: mesh 3 has 12 vertices but index 40").
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

[[noreturn]] void check_failed(const char* file, int line, const char* condition,
                               const std::string& message);

}  // namespace onav

#define ONAV_CHECK(cond)                                        \
  do {                                                          \
    if (!(cond)) ::onav::check_failed(__FILE__, __LINE__, #cond, ""); \
  } while (0)

#define ONAV_CHECK_MSG(cond, msg)                                  \
  do {                                                             \
    if (!(cond)) ::onav::check_failed(__FILE__, __LINE__, #cond, (msg)); \
  } while (0)
