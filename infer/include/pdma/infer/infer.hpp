// pdma::infer — load a self-verifying pinning model and make certified pinning decisions in microseconds.
#pragma once

#include "pdma/core/sha256.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
