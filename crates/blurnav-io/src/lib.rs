//! blurnav-io: Readers and writers for event recordings: AEDAT4, AEDAT2/3, EVT2/3, DAT, text, npy, HDF5.
