/** Pose in image metadata: the client's writer (see writer.ts) and its orientation convention. */
export * from './orientation.ts';
export * from './writer.ts';
export * from './capture.ts';
