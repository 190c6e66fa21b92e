#pragma once
// Range checks for the fields of an options struct. Each throws glove::Error with the caller's
// subject, the struct and field, the value and what it must be, e.g.
//   "tracker: TrackerOptions::lost_window is 0, not in 1..1048576".
// Header-only: common/ is an interface library.
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "common/error.h"

namespace glove {

class OptionChecks {
 public:
  // what: the subject of the error (a frame, "tracker", "solve_projected_lm"); type: the struct.
  OptionChecks(std::string what, const char* type) : what_(std::move(what)), type_(type) {}

  // An integer in lo..hi.
  void count(long long v, long long lo, long long hi, const char* name) const {
    if (v >= lo && v <= hi) return;
    char msg[160];
    std::snprintf(msg, sizeof msg, "%s::%s is %lld, not in %lld..%lld", type_, name, v, lo, hi);
    throw Error(what_, msg);
  }
  // A number in [lo, hi]. NaN never is; an infinity only when that bound is one.
  void number(double v, double lo, double hi, const char* name) const {
    if (v >= lo && v <= hi) return;
    char msg[200];
    std::snprintf(msg, sizeof msg, "%s::%s is %g, not a number in [%g, %g]", type_, name, v, lo,
                  hi);
    throw Error(what_, msg);
  }
  // A number in (lo, hi]: above lo.
  void above(double v, double lo, double hi, const char* name) const {
    if (v > lo && v <= hi) return;
    char msg[200];
    std::snprintf(msg, sizeof msg, "%s::%s is %g, not a number in (%g, %g]", type_, name, v, lo,
                  hi);
    throw Error(what_, msg);
  }
  // A finite number above 0 / at least 0 (a length, an area, a factor).
  void positive(double v, const char* name) const {
    if (std::isfinite(v) && v > 0) return;
    fail(v, name, "a finite number above 0 is needed");
  }
  void nonnegative(double v, const char* name) const {
    if (std::isfinite(v) && v >= 0) return;
    fail(v, name, "a finite number of at least 0 is needed");
  }
  // Any other requirement: "Type::name is v: <wanted>".
  [[noreturn]] void fail(double v, const char* name, const char* wanted) const {
    char msg[240];
    std::snprintf(msg, sizeof msg, "%s::%s is %g: %s", type_, name, v, wanted);
    throw Error(what_, msg);
  }

 private:
  std::string what_;
  const char* type_;
};

}  // namespace glove
