/* placeholder: run the codegen target */
#include "skid_model_gen.h"
