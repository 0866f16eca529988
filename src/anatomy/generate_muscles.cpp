#include "builder.hpp"

namespace anatomirror::anatomy::detail {

void add_muscles(Builder& /*b*/) {}

}  // namespace anatomirror::anatomy::detail
