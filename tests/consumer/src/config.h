// The consumer's own src/config.h, at the relative path of one of adaptune's headers, on the
// consumer's include path before adaptune's: adaptune's headers, which include theirs as
// "adaptune/src/config.h", must not take this one for it (nor the consumer adaptune's for this).
#pragma once

namespace consumer {
inline constexpr const char* kOwnConfig = "the consumer's own src/config.h";
}  // namespace consumer
