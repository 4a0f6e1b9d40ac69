function mpc = three_bus_as_distributed
%THREE_BUS_AS_DISTRIBUTED  A three-bus system written for the importer's tests with
%   what distributed files carry: a generator with mBase = 0, an out-of-service
%   generator, two generators in service on one bus, a series capacitor (negative x), parallel circuits, an off-nominal tap
%   with a phase shift, and the generators' fuel (mpc.genfuel).

%% MATPOWER Case Format : Version 2
mpc.version = '2';
mpc.baseMVA = 100;

%% bus data
%	bus_i	type	Pd	Qd	Gs	Bs	area	Vm	Va	baseKV	zone	Vmax	Vmin
mpc.bus = [
	1	3	0	0	0	0	1	1.02	0	230	1	1.1	0.9;
	2	2	50	10	0	0	1	1.01	-2	230	1	1.1	0.9;
	3	1	120	40	0	5	1	1	-5	230	1	1.1	0.9;
];

%% generator data
%	bus	Pg	Qg	Qmax	Qmin	Vg	mBase	status	Pmax	Pmin
mpc.gen = [
	1	90	20	200	-100	1.02	200	1	250	0;
	2	80	30	25	-25	1.01	0	1	100	0;
	2	10	0	10	-10	1.01	50	0	20	0;
	2	30	5	20	-20	1.01	50	1	40	0;
];

%% branch data
%	fbus	tbus	r	x	b	rateA	rateB	rateC	ratio	angle	status	angmin	angmax
mpc.branch = [
	1	2	0.01	0.08	0.02	0	0	0	0	0	1	-360	360;
	1	3	0.01	0.10	0.02	0	0	0	0	0	1	-360	360;
	1	3	0.01	0.10	0.02	0	0	0	0	0	1	-360	360;
	2	3	0.005	-0.02	0	0	0	0	0	0	1	-360	360;
	2	3	0.01	0.12	0	0	0	0	1.025	3	1	-360	360;
];

%% generator fuel
mpc.genfuel = {
	'coal';
	'hydro';
	'wind';
	'solar';
};
