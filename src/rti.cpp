// placeholder until implemented
#include "skid/rti.hpp"
