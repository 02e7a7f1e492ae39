#pragma once
// Checking that bad input is refused with a message that names the problem.

#include <gtest/gtest.h>

#include <initializer_list>
#include <string>

#include "mimic/errors.h"

namespace mimic::testing {

/// Runs `call`, which must throw InvalidInput whose message holds each of `parts`; a call that
/// returns fails the test.
template <class F>
void expect_refused(F&& call, std::initializer_list<std::string> parts) {
  try {
    call();
    ADD_FAILURE() << "accepted; expected an error with \"" << *parts.begin() << "\"";
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    for (const std::string& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos) << message;
    }
  }
}

}  // namespace mimic::testing
