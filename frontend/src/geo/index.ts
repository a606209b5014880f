/** WGS-84 geodesy for the client: ECEF/ENU conversions and Karney geodesics. */
export * from './wgs84.ts';
export * from './geodesic.ts';
