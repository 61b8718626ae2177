// A watch on a stream's activity: a thread that calls `on_idle` when nothing touched the watch
// for the timeout while it is active (servosink: no buffer for gap-timeout while PLAYING makes
// the servos safe). No GStreamer; the timeout is read again every period, so a property change
// reaches it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

namespace mimic {

class IdleWatch {
 public:
  // The timeout in ms (0 = never), read once per period (a quarter of it, at least 5 ms; 100 ms
  // when 0).
  using Timeout = std::function<unsigned()>;
  // Called on the watch's thread, every period while idle, with how long it was idle and the
  // timeout (ms). It must not throw.
  using OnIdle = std::function<void(long long idle_ms, unsigned timeout_ms)>;

  IdleWatch() = default;
  ~IdleWatch() { stop(); }
  IdleWatch(const IdleWatch&) = delete;
  IdleWatch& operator=(const IdleWatch&) = delete;

  // Starts the thread (stops a running one first); counts from now.
  void start(Timeout timeout, OnIdle on_idle);
  // Stops and joins the thread (at once: it waits on a condition variable).
  void stop();
  bool running() const { return thread_.joinable(); }

  // Activity now.
  void touch();
  // Only an active watch calls on_idle (servosink: while PLAYING); becoming active counts from
  // now.
  void set_active(bool active);
  bool active() const { return active_.load(); }

 private:
  void run(Timeout timeout, OnIdle on_idle);
  static std::int64_t now_us();

  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool quit_ = false;  // under mu_
  std::atomic<bool> active_{false};
  std::atomic<std::int64_t> last_us_{0};
};

}  // namespace mimic
