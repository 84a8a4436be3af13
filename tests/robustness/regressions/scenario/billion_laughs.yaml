a: &a [lol, lol]
b: &b [*a, *a]
c: [*b, *b]
