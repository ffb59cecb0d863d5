version: 1
name: bad
scenes:
  generator: apartment
  seeds: [1]
  params: {n_rooms: 2}
episodes_per_scene: 1
protocol: {max_steps: 20}
xa: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
xb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
xc: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
xd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
xe: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
xf: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
xg: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
xh: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
xi: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
