"""The scenes that ship with warpsph (installed as the package warpsph.scenes): `warpsph run NAME` finds them
by name from any folder, and `warpsph scenes` lists them."""
