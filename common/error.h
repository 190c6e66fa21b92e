#pragma once
// One exception type for every user-facing failure: it always names the thing (usually a file)
// and what is wrong with it, so the CLI can print it and exit non-zero.
#include <stdexcept>
#include <string>

namespace glove {

class Error : public std::runtime_error {
 public:
  Error(const std::string& subject, const std::string& problem)
      : std::runtime_error(subject.empty() ? problem : subject + ": " + problem),
        subject_(subject),
        problem_(problem) {}
  const std::string& subject() const { return subject_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string subject_;
  std::string problem_;
};

// An output that could not be written (a full disk, a failed rename): not the input's fault, so
// the CLI exits 3 rather than 2 (docs/cli.md).
class WriteError : public Error {
 public:
  using Error::Error;
};

}  // namespace glove
