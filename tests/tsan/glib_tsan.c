/* ThreadSanitizer and GLib's mutexes (make test-tsan; docs/reliability.md, "ThreadSanitizer").
 *
 * On Linux GLib implements GMutex and GCond with futexes, which ThreadSanitizer cannot see: every
 * GST_OBJECT_LOCK, every queue hand-over, looks like no synchronisation at all, and TSan reports
 * races on data that is in fact guarded. GLib is not rebuilt with TSan; instead the test program
 * defines g_mutex_lock & co. itself (exported, so that libgstreamer, the plugins and the mimic
 * plugin bind to them), calls GLib's own through dlsym(RTLD_NEXT) and tells TSan what they do
 * with its annotations: acquiring a mutex acquires its address, releasing releases it, and a
 * condition wait releases and re-acquires. The locking itself is GLib's, unchanged. The same for
 * GAsyncQueue (how GstHarness hands buffers to the test): a push releases the queue, a pop
 * acquires it. (GRecMutex and GRWLock are pthread objects in GLib, which TSan intercepts already.)
 *
 * GStreamer hands buffers between threads by reference counts (atomic operations inside
 * libgstreamer), and whoever drops the last reference frees the buffer, its memory and its metas:
 * each gst_mini_object_unref releases and acquires the object's address (the object cannot be
 * read here: another thread may just have freed it), so that the thread dropping the last
 * reference is ordered after what the others did with it.
 *
 * What this cannot reach: calls inside GLib and inside libgstreamer themselves (they bind to their
 * own functions). suppressions.txt lists the system libraries whose own threads remain unseen.
 */
#include <gst/gst.h>
#define _GNU_SOURCE
#include <dlfcn.h>
#include <glib.h>
#include <sanitizer/tsan_interface.h>
#include <stdlib.h>

static void* real(const char* name) {
  void* f = dlsym(RTLD_NEXT, name);
  if (!f) abort();
  return f;
}

#define REAL(ret, name, ...)                            \
  static ret (*real_##name)(__VA_ARGS__);               \
  if (!__atomic_load_n(&real_##name, __ATOMIC_ACQUIRE)) \
  __atomic_store_n(&real_##name, (ret(*)(__VA_ARGS__))real(#name), __ATOMIC_RELEASE)

void g_mutex_lock(GMutex* m) {
  REAL(void, g_mutex_lock, GMutex*);
  real_g_mutex_lock(m);
  __tsan_acquire(m);
}

void g_mutex_unlock(GMutex* m) {
  REAL(void, g_mutex_unlock, GMutex*);
  __tsan_release(m);
  real_g_mutex_unlock(m);
}

gboolean g_mutex_trylock(GMutex* m) {
  REAL(gboolean, g_mutex_trylock, GMutex*);
  const gboolean got = real_g_mutex_trylock(m);
  if (got) __tsan_acquire(m);
  return got;
}

void g_cond_wait(GCond* c, GMutex* m) {
  REAL(void, g_cond_wait, GCond*, GMutex*);
  __tsan_release(m);
  real_g_cond_wait(c, m);
  __tsan_acquire(m);
}

gboolean g_cond_wait_until(GCond* c, GMutex* m, gint64 end_time) {
  REAL(gboolean, g_cond_wait_until, GCond*, GMutex*, gint64);
  __tsan_release(m);
  const gboolean signalled = real_g_cond_wait_until(c, m, end_time);
  __tsan_acquire(m);
  return signalled;
}

void g_async_queue_push(GAsyncQueue* q, gpointer data) {
  REAL(void, g_async_queue_push, GAsyncQueue*, gpointer);
  __tsan_release(q);
  real_g_async_queue_push(q, data);
}

void g_async_queue_push_front(GAsyncQueue* q, gpointer data) {
  REAL(void, g_async_queue_push_front, GAsyncQueue*, gpointer);
  __tsan_release(q);
  real_g_async_queue_push_front(q, data);
}

gpointer g_async_queue_pop(GAsyncQueue* q) {
  REAL(gpointer, g_async_queue_pop, GAsyncQueue*);
  gpointer d = real_g_async_queue_pop(q);
  __tsan_acquire(q);
  return d;
}

gpointer g_async_queue_try_pop(GAsyncQueue* q) {
  REAL(gpointer, g_async_queue_try_pop, GAsyncQueue*);
  gpointer d = real_g_async_queue_try_pop(q);
  if (d) __tsan_acquire(q);
  return d;
}

gpointer g_async_queue_timeout_pop(GAsyncQueue* q, guint64 timeout) {
  REAL(gpointer, g_async_queue_timeout_pop, GAsyncQueue*, guint64);
  gpointer d = real_g_async_queue_timeout_pop(q, timeout);
  if (d) __tsan_acquire(q);
  return d;
}

void gst_mini_object_unref(GstMiniObject* o) {
  REAL(void, gst_mini_object_unref, GstMiniObject*);
  __tsan_release(o);
  __tsan_acquire(o);
  real_gst_mini_object_unref(o);
}

/* GBytes (the payload of marker metadata) are immutable and shared between buffers: a reader in
 * one thread, the last unref in another. Each unref releases and acquires the bytes' address. */
void g_bytes_unref(GBytes* b) {
  REAL(void, g_bytes_unref, GBytes*);
  if (b) {
    __tsan_release(b);
    __tsan_acquire(b);
  }
  real_g_bytes_unref(b);
}

/* GRecMutex and GRWLock are pthread objects: TSan sees them. They pass through here only so that
 * the pthread call, which GLib makes as a tail call, is attributed to this program rather than to
 * the library that called GLib (suppressions.txt ignores what libgstreamer calls itself). */
void g_rec_mutex_lock(GRecMutex* m) {
  REAL(void, g_rec_mutex_lock, GRecMutex*);
  real_g_rec_mutex_lock(m);
}
void g_rec_mutex_unlock(GRecMutex* m) {
  REAL(void, g_rec_mutex_unlock, GRecMutex*);
  real_g_rec_mutex_unlock(m);
}
gboolean g_rec_mutex_trylock(GRecMutex* m) {
  REAL(gboolean, g_rec_mutex_trylock, GRecMutex*);
  return real_g_rec_mutex_trylock(m);
}
void g_rw_lock_writer_lock(GRWLock* l) {
  REAL(void, g_rw_lock_writer_lock, GRWLock*);
  real_g_rw_lock_writer_lock(l);
}
void g_rw_lock_writer_unlock(GRWLock* l) {
  REAL(void, g_rw_lock_writer_unlock, GRWLock*);
  real_g_rw_lock_writer_unlock(l);
}
gboolean g_rw_lock_writer_trylock(GRWLock* l) {
  REAL(gboolean, g_rw_lock_writer_trylock, GRWLock*);
  return real_g_rw_lock_writer_trylock(l);
}
void g_rw_lock_reader_lock(GRWLock* l) {
  REAL(void, g_rw_lock_reader_lock, GRWLock*);
  real_g_rw_lock_reader_lock(l);
}
void g_rw_lock_reader_unlock(GRWLock* l) {
  REAL(void, g_rw_lock_reader_unlock, GRWLock*);
  real_g_rw_lock_reader_unlock(l);
}
gboolean g_rw_lock_reader_trylock(GRWLock* l) {
  REAL(gboolean, g_rw_lock_reader_trylock, GRWLock*);
  return real_g_rw_lock_reader_trylock(l);
}
