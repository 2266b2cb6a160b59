// placeholder until implemented
#include "skid/model.hpp"
