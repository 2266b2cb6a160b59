// placeholder until implemented
#include "skid/protocol.hpp"
