// No heap allocation per decision after construction: the global operator new is replaced in this test binary and
// counts every call.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <span>
#include <vector>

#include "pdma/infer/decide.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_util.hpp"

namespace {
std::atomic<long> g_news{0};
}

void* operator new(std::size_t size) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  g_news.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& t) noexcept { return operator new(size, t); }
// The replaced operator new allocates with malloc, so free() is the matching release.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace pdma;

TEST(NoAllocation, DecideAfterConstruction) {
  const infer::Model model = test::random_model(10, {128, 128}, 2);
  std::vector<pinning::Graph> graphs;
  pinning::Rng rng(8);
  for (int k = 0; k < 300; ++k) graphs.push_back(pinning::erdos_renyi(10, 0.1 + 0.5 * rng.uniform01(), rng));
  std::vector<std::vector<float>> vectors;
  for (const auto& g : graphs) {
    vectors.emplace_back(model.input_size());
    pinning::vectorize_laplacian(g, vectors.back().data());
  }
  for (bool rate : {true, false})
    for (int budget : {0, 32}) {
      infer::DecideOptions o;
      o.compute_rate = rate;
      o.search_budget = budget;
      o.rate_candidates = budget / 4;
      infer::Decider dec(model, o, 64);
      std::vector<infer::Decision> batch(graphs.size());
      dec.decide_batch(std::span<const pinning::Graph>(graphs), batch);  // sizes the batch decisions
      infer::Decision mine;
      dec.decide(graphs[0], mine);
      const long before = g_news.load();
      for (std::size_t k = 0; k < graphs.size(); ++k) {
        (void)dec.decide(graphs[k]);
        (void)dec.decide(std::span<const float>(vectors[k]));
        dec.decide(graphs[k], mine);
      }
      dec.decide_batch(std::span<const pinning::Graph>(graphs), batch);
      EXPECT_EQ(g_news.load() - before, 0) << "rate " << rate << ", budget " << budget;
    }
}

TEST(NoAllocation, TheCounterCounts) {
  const long before = g_news.load();
  auto* p = new std::vector<int>(10);
  delete p;
  EXPECT_GE(g_news.load() - before, 2);
}
