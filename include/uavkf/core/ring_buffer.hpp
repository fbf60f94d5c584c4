#pragma once
// A fixed-capacity ring buffer on std::array: no heap, ever (the storage is part of the
// object). Elements are addressed from the oldest (index 0) to the newest (size() − 1).
//
// Two ways in:
//   push(x)            appends x as the newest; when full the oldest is overwritten.
//   insert_sorted(x)   keeps the buffer ordered by a key (a sample's time of validity t_s by
//                      default): samples that arrive out of order are put in their place.
//                      Elements with an equal key keep their arrival order (stable).
// Both report whether an element had to be dropped, so an owner can count overflows — the
// role of PX4 EKF2's RingBuffer (src/modules/ekf2/EKF/RingBuffer.h), which overwrites its
// oldest element silently and relies on its callers to rate-limit pushes.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <utility>

namespace uavkf {

/// What an insertion did: kept everything, or dropped one element to make room.
enum class RingInsert : std::uint8_t {
  Inserted,       ///< stored; nothing dropped
  DroppedOldest,  ///< stored; the buffer was full and its oldest element was dropped
  DroppedNew,     ///< the buffer was full and the new element would have been the oldest: not stored
};

namespace detail {
/// The default ordering key of insert_sorted: the member t_s (time of validity, s).
struct ValidityTime {
  template <class T>
  constexpr auto operator()(const T& x) const -> decltype(x.t_s) {
    return x.t_s;
  }
};
}  // namespace detail

template <class T, std::size_t N>
class RingBuffer {
  static_assert(N > 0, "a ring buffer holds at least one element");

 public:
  using value_type = T;

  static constexpr std::size_t capacity() { return N; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == N; }
  void clear() { head_ = size_ = 0; }

  /// i-th element from the oldest (0) to the newest (size() − 1); i < size() is the caller's.
  const T& operator[](std::size_t i) const { return data_[wrap(head_ + i)]; }
  T& operator[](std::size_t i) { return data_[wrap(head_ + i)]; }
  const T& oldest() const { return (*this)[0]; }
  const T& newest() const { return (*this)[size_ - 1]; }
  T& oldest() { return (*this)[0]; }
  T& newest() { return (*this)[size_ - 1]; }

  /// Appends x as the newest element; when full, the oldest is overwritten (DroppedOldest).
  RingInsert push(const T& x) {
    RingInsert r = RingInsert::Inserted;
    if (full()) {
      pop_oldest();
      r = RingInsert::DroppedOldest;
    }
    data_[wrap(head_ + size_)] = x;
    ++size_;
    return r;
  }

  /// Removes the oldest element (no-op when empty).
  void pop_oldest() {
    if (empty()) return;
    head_ = wrap(head_ + 1);
    --size_;
  }

  /// Inserts x after every element whose key is ≤ key(x), so the buffer stays in key order
  /// if it was (stable for equal keys). The search runs from the newest element backwards: an
  /// in-order arrival costs O(1), one that overtakes k elements O(k). When full, the oldest
  /// element is dropped to make room — or x itself, when x would have been the oldest.
  template <class Key = detail::ValidityTime>
  RingInsert insert_sorted(const T& x, Key key = {}) {
    RingInsert r = RingInsert::Inserted;
    if (full()) {
      if (key(x) < key(oldest())) return RingInsert::DroppedNew;
      pop_oldest();
      r = RingInsert::DroppedOldest;
    }
    std::size_t pos = size_;
    const auto k = key(x);
    while (pos > 0 && k < key((*this)[pos - 1])) {
      (*this)[pos] = (*this)[pos - 1];  // index size_ is the free slot after the newest
      --pos;
    }
    ++size_;
    (*this)[pos] = x;
    return r;
  }

 private:
  static constexpr std::size_t wrap(std::size_t i) { return i % N; }

  std::array<T, N> data_{};
  std::size_t head_ = 0;  ///< storage index of the oldest element
  std::size_t size_ = 0;
};

}  // namespace uavkf
