#include "core/idle_watch.hpp"

#include <algorithm>
#include <chrono>
#include <utility>

namespace mimic {

std::int64_t IdleWatch::now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void IdleWatch::start(Timeout timeout, OnIdle on_idle) {
  stop();
  touch();
  {
    std::lock_guard<std::mutex> l(mu_);
    quit_ = false;
  }
  thread_ = std::thread(&IdleWatch::run, this, std::move(timeout), std::move(on_idle));
}

void IdleWatch::stop() {
  {
    std::lock_guard<std::mutex> l(mu_);
    quit_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void IdleWatch::touch() { last_us_.store(now_us()); }

void IdleWatch::set_active(bool active) {
  if (active) touch();
  active_.store(active);
}

void IdleWatch::run(Timeout timeout, OnIdle on_idle) {
  std::unique_lock<std::mutex> lk(mu_);
  while (!quit_) {
    const unsigned ms = timeout();
    cv_.wait_for(lk, std::chrono::milliseconds(ms ? std::max(5u, ms / 4) : 100));
    if (quit_) break;
    if (!ms || !active_.load()) continue;
    const std::int64_t idle_us = now_us() - last_us_.load();
    if (idle_us < std::int64_t(ms) * 1000) continue;
    lk.unlock();
    on_idle(idle_us / 1000, ms);
    lk.lock();
  }
}

}  // namespace mimic
