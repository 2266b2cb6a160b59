// placeholder until implemented
#include "skid/config.hpp"
