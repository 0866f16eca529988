#include "builder.hpp"

namespace anatomirror::anatomy::detail {

void add_bones(Builder& /*b*/) {}

}  // namespace anatomirror::anatomy::detail
